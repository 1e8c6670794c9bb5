pybind11_add_module(_core MODULE module.cpp control_bindings.cpp sim_bindings.cpp log_bindings.cpp loop_bindings.cpp)
target_link_libraries(_core PRIVATE coman_core coman_sim coman_msgs coman_daemon_lib)
if(SKBUILD)
  install(TARGETS _core LIBRARY DESTINATION coman)
  # The robot's data as package data, found relative to the package (coman.data_path()):
  # nothing points back at the source checkout, so the installed package can move.
  install(DIRECTORY ${PROJECT_SOURCE_DIR}/config ${PROJECT_SOURCE_DIR}/models DESTINATION coman/data)
endif()
