# coman_sim: the simulated SEA robot (reduced switched-model plant and contact plant).
# Depends on coman_core only; no threads, clocks or I/O.
add_library(coman_sim
  src/plant.cpp
  src/reduced_plant.cpp
  src/floating_base.cpp
  src/contact_plant.cpp
  src/simulate.cpp
  src/imperfections.cpp
)
add_library(coman::sim ALIAS coman_sim)
target_include_directories(coman_sim PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(coman_sim PUBLIC coman_core)
