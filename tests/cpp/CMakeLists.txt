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
