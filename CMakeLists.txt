cmake_minimum_required(VERSION 3.22)
project(coman VERSION 0.1.0 LANGUAGES CXX)

# COMAN compliant-humanoid control stack.  One build for the C++ libraries, the daemon,
# the Python extension (driven by scikit-build-core from python/pyproject.toml), the
# GoogleTest tests and the Google Benchmark targets.

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(COMAN_WERROR "Treat warnings as errors (on in CI)" OFF)
option(COMAN_BUILD_TESTS "Build the GoogleTest tests" ON)
option(COMAN_BUILD_BENCH "Build the Google Benchmark targets" ON)
option(COMAN_BUILD_PYTHON "Build the pybind11 extension" ON)

add_compile_options(-Wall -Wextra)
if(COMAN_WERROR)
  add_compile_options(-Werror)
endif()

find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(urdfdom REQUIRED)
find_package(yaml-cpp REQUIRED)

add_subdirectory(msgs)
include(cmake/Mujoco.cmake)   # before cpp/sim: the MuJoCo plant
add_subdirectory(cpp/core)
add_subdirectory(cpp/sim)
find_package(Threads REQUIRED)
add_subdirectory(cpp/hal)
add_subdirectory(cpp/daemon)

if(COMAN_BUILD_PYTHON)
  find_package(Python 3.9 COMPONENTS Interpreter Development.Module REQUIRED)
  # pybind11 from PyPI (in the build's Python environment): NumPy 2 needs pybind11 >= 2.12,
  # newer than Debian 12's 2.10.
  execute_process(COMMAND ${Python_EXECUTABLE} -m pybind11 --cmakedir
                  OUTPUT_VARIABLE _coman_pybind11_dir OUTPUT_STRIP_TRAILING_WHITESPACE
                  RESULT_VARIABLE _coman_pybind11_rc ERROR_QUIET)
  if(_coman_pybind11_rc EQUAL 0)
    set(pybind11_DIR "${_coman_pybind11_dir}" CACHE PATH "pybind11 CMake package (PyPI)" FORCE)
  endif()
  find_package(pybind11 2.12 CONFIG REQUIRED)
  add_subdirectory(python/bindings)
endif()

if(COMAN_BUILD_TESTS)
  enable_testing()
  find_package(GTest REQUIRED)
  add_subdirectory(tests/cpp)
endif()

if(COMAN_BUILD_BENCH)
  find_package(benchmark REQUIRED)
  add_subdirectory(bench)
endif()

include(cmake/ComanExport.cmake)   # find_package(coman): the installed coman::core
