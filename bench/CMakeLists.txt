# Benchmarks (Google Benchmark).
#
# bench_dynamics times the planar closed-form dynamics of coman_core and, when Pinocchio
# is available, Pinocchio's C++ algorithms on the same models in the same run.
#
# Pinocchio is optional and used header-only: only its headers and the Boost headers next
# to them are put on the include path (as SYSTEM includes, so -Wall -Wextra -Werror keeps
# applying to our code only).  We deliberately do not call find_package(pinocchio): its
# config drags in urdfdom 6, coal, OpenMP and Boost components from the pin wheel, and
# coman_core links Debian's urdfdom 3 -- the two must never meet in one build or process.
# The benchmark builds the Pinocchio model programmatically from our PlanarModel, so no
# Pinocchio library is linked at all.
add_executable(bench_dynamics bench_dynamics.cpp)
target_include_directories(bench_dynamics PRIVATE ${PROJECT_SOURCE_DIR}/tests/cpp)   # alloc_counter.hpp
target_link_libraries(bench_dynamics PRIVATE coman_core benchmark::benchmark)
target_compile_definitions(bench_dynamics PRIVATE COMAN_SOURCE_DIR="${PROJECT_SOURCE_DIR}")

# --- Locate Pinocchio ---------------------------------------------------------------------
# Default: the cmeel prefix of the pin wheel inside the Python environment used for the
# build (scikit-build-core sets Python_EXECUTABLE; with COMAN_BUILD_PYTHON=OFF we look for
# an interpreter ourselves, preferring an active virtualenv and then the project's .venv).
set(_coman_bench_python "")
if(Python_EXECUTABLE)
  set(_coman_bench_python "${Python_EXECUTABLE}")
elseif(Python3_EXECUTABLE)
  set(_coman_bench_python "${Python3_EXECUTABLE}")
else()
  set(_coman_py_hints "${PROJECT_SOURCE_DIR}/.venv/bin")
  if(DEFINED ENV{VIRTUAL_ENV} AND NOT "$ENV{VIRTUAL_ENV}" STREQUAL "")
    list(PREPEND _coman_py_hints "$ENV{VIRTUAL_ENV}/bin")
  endif()
  find_program(COMAN_BENCH_PYTHON NAMES python3 python HINTS ${_coman_py_hints}
    DOC "Python interpreter whose site-packages may hold the pin wheel (cmeel.prefix)")
  if(COMAN_BENCH_PYTHON)
    set(_coman_bench_python "${COMAN_BENCH_PYTHON}")
  endif()
endif()

set(_coman_pin_default "")
if(_coman_bench_python)
  execute_process(
    COMMAND "${_coman_bench_python}" -c "import sysconfig; print(sysconfig.get_paths()['purelib'])"
    OUTPUT_VARIABLE _coman_purelib OUTPUT_STRIP_TRAILING_WHITESPACE
    RESULT_VARIABLE _coman_purelib_rc ERROR_QUIET)
  if(_coman_purelib_rc EQUAL 0 AND EXISTS "${_coman_purelib}/cmeel.prefix/include/pinocchio/config.hpp")
    set(_coman_pin_default "${_coman_purelib}/cmeel.prefix")
  endif()
endif()

# Set it to an empty string to build without the comparison.  The default is computed on
# the first configure only (it is a cache variable): a build directory configured before
# the venv had the pin wheel needs -DCOMAN_PINOCCHIO_PREFIX=<site-packages>/cmeel.prefix.
set(COMAN_PINOCCHIO_PREFIX "${_coman_pin_default}" CACHE PATH
  "Install prefix of Pinocchio (include/pinocchio, Boost headers) for the comparison in bench_dynamics; empty = none")

set(_coman_have_pinocchio OFF)
if(COMAN_PINOCCHIO_PREFIX AND EXISTS "${COMAN_PINOCCHIO_PREFIX}/include/pinocchio/config.hpp")
  find_path(COMAN_PINOCCHIO_BOOST_INCLUDE_DIR boost/version.hpp
    HINTS "${COMAN_PINOCCHIO_PREFIX}/include" NO_CACHE)
  if(COMAN_PINOCCHIO_BOOST_INCLUDE_DIR)
    set(_coman_have_pinocchio ON)
  else()
    message(STATUS "bench_dynamics: Pinocchio found in ${COMAN_PINOCCHIO_PREFIX} but no Boost headers; "
                   "building without the Pinocchio comparison")
  endif()
endif()

if(_coman_have_pinocchio)
  file(STRINGS "${COMAN_PINOCCHIO_PREFIX}/include/pinocchio/config.hpp" _coman_pin_version
    REGEX "define PINOCCHIO_VERSION \"")
  string(REGEX REPLACE ".*\"(.*)\".*" "\\1" _coman_pin_version "${_coman_pin_version}")
  # Isolated include directory: only pinocchio/ and boost/ from the prefix, so that nothing
  # else in it (urdfdom 6 headers, zlib, tinyxml2, ...) can shadow a system header.
  set(_coman_pin_inc "${CMAKE_CURRENT_BINARY_DIR}/pinocchio-include")
  file(MAKE_DIRECTORY "${_coman_pin_inc}")
  foreach(_d pinocchio boost)
    if(_d STREQUAL "pinocchio")
      set(_src "${COMAN_PINOCCHIO_PREFIX}/include/pinocchio")
    else()
      set(_src "${COMAN_PINOCCHIO_BOOST_INCLUDE_DIR}/boost")
    endif()
    file(REMOVE "${_coman_pin_inc}/${_d}")
    file(CREATE_LINK "${_src}" "${_coman_pin_inc}/${_d}" SYMBOLIC)
  endforeach()
  target_include_directories(bench_dynamics SYSTEM PRIVATE "${_coman_pin_inc}"
    "${COMAN_PINOCCHIO_PREFIX}/include/pinocchio/deprecated")
  # Header-only use: PINOCCHIO_ENABLE_TEMPLATE_INSTANTIATION stays undefined, so every
  # algorithm is instantiated (and inlined) in bench_dynamics itself.
  target_compile_definitions(bench_dynamics PRIVATE
    COMAN_BENCH_WITH_PINOCCHIO=1
    BOOST_MPL_CFG_NO_PREPROCESSED_HEADERS
    BOOST_MPL_LIMIT_LIST_SIZE=30
    BOOST_MPL_LIMIT_VECTOR_SIZE=30
    BOOST_FUSION_INVOKE_MAX_ARITY=12)
  message(STATUS "bench_dynamics: comparing against Pinocchio ${_coman_pin_version} (header-only) "
                 "from ${COMAN_PINOCCHIO_PREFIX}")
else()
  message(STATUS "bench_dynamics: Pinocchio not found (COMAN_PINOCCHIO_PREFIX='${COMAN_PINOCCHIO_PREFIX}'); "
                 "building the benchmark without the Pinocchio comparison")
endif()

# coman_sim: plant benchmarks (bench_plant; bench/run_plant adds MuJoCo in the same run).
add_executable(bench_plant bench_plant.cpp)
target_link_libraries(bench_plant PRIVATE coman_sim benchmark::benchmark)
target_compile_definitions(bench_plant PRIVATE COMAN_SOURCE_DIR="${PROJECT_SOURCE_DIR}")

# The daemon's loop walking the simulated robot (ControlLoop + HAL + plant, no LCM thread).
add_executable(bench_walk bench_walk.cpp)
target_link_libraries(bench_walk PRIVATE coman_daemon_lib coman_sim benchmark::benchmark)
target_compile_definitions(bench_walk PRIVATE COMAN_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
# end coman_sim

# Fuzz driver of the daemon's inbound decoders (plain executable; docs/performance.md,
# "Inbound fuzzing"): the fuzzer of tests/cpp/test_inbound_fuzz, 1e6 messages by default.
if(TARGET coman_daemon_lib)
  add_executable(fuzz_inbound fuzz_inbound.cpp)
  target_include_directories(fuzz_inbound PRIVATE ${PROJECT_SOURCE_DIR}/tests/cpp)   # inbound_fuzz.hpp
  target_link_libraries(fuzz_inbound PRIVATE coman_daemon_lib)
  target_compile_definitions(fuzz_inbound PRIVATE COMAN_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
endif()
