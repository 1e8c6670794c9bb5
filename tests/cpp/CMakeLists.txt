include(GoogleTest)

function(coman_test name)
  add_executable(${name} ${ARGN})
  target_link_libraries(${name} PRIVATE coman_core GTest::gtest GTest::gtest_main)
  target_compile_definitions(${name} PRIVATE COMAN_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60)
endfunction()

coman_test(test_dynamics test_dynamics.cpp)
coman_test(test_flexible_energy test_flexible_energy.cpp)
coman_test(test_model_errors test_model_errors.cpp)
coman_test(test_no_alloc_dynamics test_no_alloc_dynamics.cpp)
coman_test(test_controllers test_controllers.cpp)
coman_test(test_cop_feedback test_cop_feedback.cpp)
coman_test(test_ds_whole_body test_ds_whole_body.cpp)
coman_test(test_feedforward_terms test_feedforward_terms.cpp)
coman_test(test_model_coordinates test_model_coordinates.cpp)
coman_test(test_feedforward_to_the_bit test_feedforward_to_the_bit.cpp)

# coman_sim: the simulated plants.
# (test_sim_common and test_sim_no_alloc run every plant of the registry, MuJoCo's too: a
# build without MuJoCo fails them rather than skipping; test_sim_mujoco needs the class.)
set(_coman_sim_tests test_sim_reduced test_sim_contact test_floating_base_to_the_bit test_sincos test_sim_common test_sim_no_alloc test_sim_imperfections)
if(COMAN_MUJOCO_FOUND)
  list(APPEND _coman_sim_tests test_sim_mujoco test_sim_mujoco_stages)
endif()
foreach(_t ${_coman_sim_tests})
  coman_test(${_t} ${_t}.cpp)
  target_link_libraries(${_t} PRIVATE coman_sim)
endforeach()
# end coman_sim
coman_test(test_lcm_types test_lcm_types.cpp)
target_link_libraries(test_lcm_types PRIVATE coman_msgs)
if(TARGET coman_sim)
  coman_test(test_cop_estimate test_cop_estimate.cpp)
  target_link_libraries(test_cop_estimate PRIVATE coman_sim)
endif()
# coman_daemon_lib: the loop, its safety layer, the event log, inbound decoding (the
# reported killers and a structure-aware fuzzer of every inbound type) and command origin.
if(TARGET coman_daemon_lib)
  foreach(_t test_daemon_loop test_gain_blend test_daemon_safety test_controller_registry test_daemon_config test_event_log test_hmac
             test_inbound_fuzz test_inbound_origin test_inbound_reference test_robot_bridge test_rt_runner
             test_recovery_step)
    coman_test(${_t} ${_t}.cpp)
    target_link_libraries(${_t} PRIVATE coman_daemon_lib coman_hal_sim)
  endforeach()
endif()
