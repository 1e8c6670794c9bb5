# coman_daemon: the real-time loop, its configuration, the LCM I/O thread.
add_library(coman_daemon_lib STATIC daemon_config.cpp control_loop.cpp rt_runner.cpp io_thread.cpp inbound.cpp
            event_log.cpp trajectory_file.cpp gain_bounds.cpp cop_layer.cpp recovery_step.cpp hmac_sha256.cpp switch_jump.cpp gain_blend.cpp
            lcm_robot_bridge.cpp)
target_include_directories(coman_daemon_lib PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
# The plant names (header-only sim/plant_names.hpp) for sim.plant and the auto choices; no
# simulator is linked.
target_include_directories(coman_daemon_lib PRIVATE ${PROJECT_SOURCE_DIR}/cpp/sim/include)
target_link_libraries(coman_daemon_lib PUBLIC coman_core coman_hal coman_msgs yaml-cpp Threads::Threads)

# imperfections_config: the simulated robot's options, with the simulator (coman_hal_sim).
add_executable(coman_daemon main.cpp imperfections_config.cpp)
target_link_libraries(coman_daemon PRIVATE coman_daemon_lib coman_hal_sim)

if(SKBUILD)
  # Shipped inside the Python package so the tools can start it (coman.daemon_binary()).
  install(TARGETS coman_daemon RUNTIME DESTINATION coman/bin)
endif()
