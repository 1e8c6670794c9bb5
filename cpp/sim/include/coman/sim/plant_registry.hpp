// The plants by name: the one place a plant is added (src/plant_registry.cpp).  The daemon's
// --plant / sim.plant, coman.sim.make_plant(name) and `coman experiment --plants` take these
// names, and their error messages list them.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "coman/sim/plant.hpp"

namespace coman::sim {

struct PlantInfo {
  const char* name;          // "reduced", "contact", "mujoco"
  const char* description;   // one line, for --help and error messages
  // The feet are free bodies on a ground: the CoP moves, feet roll and lift, the robot can
  // fall.  The daemon's `auto` choices (FT-driven switching, CoP feedback) treat such a
  // plant like the robot; the reduced plant's feet are bolted down.
  bool free_feet;
  // Builds the plant; throws OptionsError naming the field (or what is missing).
  std::unique_ptr<Plant> (*make)(std::shared_ptr<const ComanModels>, const PlantOptions&);
};

const std::vector<PlantInfo>& plant_registry();
// nullptr when no plant has that name.
const PlantInfo* find_plant(const std::string& name);
// The names, joined by sep ("reduced, contact, mujoco").
std::string plant_names(const char* sep = ", ");

// The plant named name, from models (see load_coman_models); an unknown name throws
// OptionsError listing the registry's names.
std::unique_ptr<Plant> make_plant(const std::string& name, std::shared_ptr<const ComanModels> models,
                                  const PlantOptions& options = {});

}  // namespace coman::sim
