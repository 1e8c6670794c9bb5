# coman_core: the pure math library (models, dynamics, controllers, criteria).
# No threads, clocks or I/O beyond loading the model files.
add_library(coman_core
  src/robot_description.cpp
  src/planar_model.cpp
  src/planar_dynamics.cpp
  src/coman_config.cpp
  src/flexible_joint.cpp
  src/coman_models.cpp
  src/gravity_bound.cpp
  src/feedforward.cpp
  src/controller.cpp
  src/controller_registry.cpp
  src/gains.cpp
  src/linear_model.cpp
  src/criteria.cpp
  src/cop.cpp
  src/cop_feedback.cpp
  src/ds_legs.cpp
  src/ds_whole_body.cpp
)
add_library(coman::core ALIAS coman_core)
target_include_directories(coman_core PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>)
target_include_directories(coman_core SYSTEM PRIVATE ${urdfdom_INCLUDE_DIRS})
target_link_libraries(coman_core PUBLIC Eigen3::Eigen PRIVATE ${urdfdom_LIBRARIES} yaml-cpp)
