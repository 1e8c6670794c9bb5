# Benchmarks (Google Benchmark).  Targets that compare against Pinocchio are added by
# bench/pinocchio when the pin wheel's CMake package is found.
add_executable(bench_dynamics bench_dynamics.cpp)
target_link_libraries(bench_dynamics PRIVATE coman_core benchmark::benchmark)
target_compile_definitions(bench_dynamics PRIVATE COMAN_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
