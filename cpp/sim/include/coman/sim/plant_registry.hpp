// The plants by name: the names, descriptions and kinds in plant_names.hpp (header-only),
// the factories in src/plant_registry.cpp -- the two places a plant is added.  The daemon's
// --plant / sim.plant, coman.sim.make_plant(name) and `coman experiment --plants` take these
// names, and their error messages list them.
#pragma once

#include <memory>
#include <string>

#include "coman/sim/plant.hpp"
#include "coman/sim/plant_names.hpp"

namespace coman::sim {

// The plant named name, from models (see load_coman_models); an unknown name throws
// OptionsError listing the names.  Builds throw OptionsError naming the field (or what is
// missing, e.g. a build without MuJoCo).
std::unique_ptr<Plant> make_plant(const std::string& name, std::shared_ptr<const ComanModels> models,
                                  const PlantOptions& options = {});

}  // namespace coman::sim
