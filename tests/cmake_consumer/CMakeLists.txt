# A program outside the project built against the installed coman package
# (tests/python/test_self_contained.py configures it with coman_DIR = coman.cmake_dir()).
cmake_minimum_required(VERSION 3.22)
project(coman_consumer LANGUAGES CXX)
set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
find_package(coman 0.1 CONFIG REQUIRED)
add_executable(robot_mass main.cpp)
target_link_libraries(robot_mass PRIVATE coman::core)
