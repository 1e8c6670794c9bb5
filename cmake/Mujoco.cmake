# MuJoCo's C library for the MuJoCo plant (cpp/sim/src/mujoco_plant.cpp): the libmujoco.so
# and include/ directory bundled in the `mujoco` wheel of python/requirements.txt (pinned;
# Debian 12 has no libmujoco package; docs/sim.md).  Found through the build's Python at
# configure time; the targets linking it get an RPATH to the wheel's directory.
#
# Defines the imported target coman::mujoco and COMAN_MUJOCO_FOUND.
set(COMAN_MUJOCO_FOUND OFF)
if(NOT Python_EXECUTABLE)
  find_package(Python 3.9 COMPONENTS Interpreter)
endif()
if(Python_EXECUTABLE)
  execute_process(
    COMMAND ${Python_EXECUTABLE} -c
      "import glob, os, mujoco; d = os.path.dirname(mujoco.__file__); print(mujoco.__version__); print(os.path.join(d, 'include')); print((sorted(glob.glob(os.path.join(d, 'libmujoco.so*'))) or [''])[0])"
    OUTPUT_VARIABLE _coman_mj_out OUTPUT_STRIP_TRAILING_WHITESPACE
    RESULT_VARIABLE _coman_mj_rc ERROR_QUIET)
  if(_coman_mj_rc EQUAL 0)
    string(REPLACE "\n" ";" _coman_mj_out "${_coman_mj_out}")
    list(GET _coman_mj_out 0 COMAN_MUJOCO_VERSION)
    list(GET _coman_mj_out 1 COMAN_MUJOCO_INCLUDE_DIR)
    list(GET _coman_mj_out 2 COMAN_MUJOCO_LIBRARY)
    if(EXISTS "${COMAN_MUJOCO_INCLUDE_DIR}/mujoco/mujoco.h" AND EXISTS "${COMAN_MUJOCO_LIBRARY}")
      set(COMAN_MUJOCO_FOUND ON)
    endif()
  endif()
endif()
if(COMAN_MUJOCO_FOUND)
  get_filename_component(COMAN_MUJOCO_LIBDIR "${COMAN_MUJOCO_LIBRARY}" DIRECTORY)
  add_library(coman::mujoco SHARED IMPORTED)
  set_target_properties(coman::mujoco PROPERTIES
    IMPORTED_LOCATION "${COMAN_MUJOCO_LIBRARY}"
    IMPORTED_NO_SONAME OFF
    INTERFACE_INCLUDE_DIRECTORIES "${COMAN_MUJOCO_INCLUDE_DIR}"
    INTERFACE_COMPILE_DEFINITIONS COMAN_WITH_MUJOCO)
  # Installed targets (the Python extension in site-packages) keep the path to the wheel's library.
  set(CMAKE_INSTALL_RPATH "${CMAKE_INSTALL_RPATH};${COMAN_MUJOCO_LIBDIR}")
  message(STATUS "MuJoCo ${COMAN_MUJOCO_VERSION}: ${COMAN_MUJOCO_LIBRARY}")
else()
  message(WARNING "MuJoCo's library was not found through ${Python_EXECUTABLE} (pip install the mujoco wheel "
                  "of python/requirements.txt; scripts/setup does): the 'mujoco' plant is left out of this build")
endif()
