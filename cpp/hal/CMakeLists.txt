# coman_hal: the hardware abstraction (Hal wrapper, sim / idle / robot backends).
add_library(coman_hal src/hal.cpp)
add_library(coman::hal ALIAS coman_hal)
target_include_directories(coman_hal PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(coman_hal PUBLIC coman_core coman_sim)
