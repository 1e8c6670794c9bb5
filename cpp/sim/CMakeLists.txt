# coman_sim: the simulated SEA robot (the plants of plant_registry.hpp: reduced switched-model
# plant, contact plant, MuJoCo plant).  Depends on coman_core (and MuJoCo's C library for the
# MuJoCo plant, cmake/Mujoco.cmake); no threads, clocks or I/O in a step.
add_library(coman_sim
  src/plant.cpp
  src/plant_registry.cpp
  src/reduced_plant.cpp
  src/floating_base.cpp
  src/contact_plant.cpp
  src/simulate.cpp
  src/imperfections.cpp
)
if(COMAN_MUJOCO_FOUND)
  target_sources(coman_sim PRIVATE src/mujoco_plant.cpp src/mujoco_stages.cpp)
  target_link_libraries(coman_sim PUBLIC coman::mujoco)
else()
  target_sources(coman_sim PRIVATE src/mujoco_plant_missing.cpp)
endif()
add_library(coman::sim ALIAS coman_sim)
target_include_directories(coman_sim PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(coman_sim PUBLIC coman_core)
