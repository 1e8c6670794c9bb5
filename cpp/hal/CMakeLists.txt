# coman_hal: the hardware abstraction (lifecycle, Hal wrapper, frame checks, calibration, the
# lock-free robot mailbox, the idle backend).  Depends on coman_core only: a robot build
# links no simulator.
add_library(coman_hal src/hal.cpp src/calibration.cpp)
add_library(coman::hal ALIAS coman_hal)
target_include_directories(coman_hal PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(coman_hal PUBLIC coman_core)

# coman_hal_sim: the simulated backend (sim_backend.hpp), the plant of coman_sim in-process.
add_library(coman_hal_sim INTERFACE)
add_library(coman::hal_sim ALIAS coman_hal_sim)
target_link_libraries(coman_hal_sim INTERFACE coman_hal coman_sim)
