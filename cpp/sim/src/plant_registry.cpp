// The registry's factories, in the order of kPlants (plant_names.hpp): adding a plant is an
// entry there and one here (and its own files).
#include "coman/sim/plant_registry.hpp"

#include <cstring>

#include "coman/sim/contact_plant.hpp"
#include "coman/sim/mujoco_plant.hpp"
#include "coman/sim/reduced_plant.hpp"

namespace coman::sim {

namespace {

template <class P>
std::unique_ptr<Plant> make(std::shared_ptr<const ComanModels> models, const PlantOptions& o) {
  return std::make_unique<P>(std::move(models), o);
}

struct Factory {
  const char* name;
  std::unique_ptr<Plant> (*make)(std::shared_ptr<const ComanModels>, const PlantOptions&);
};

constexpr Factory kFactories[] = {
    {"reduced", &make<ReducedPlant>},
    {"contact", &make<ContactPlant>},
    {"mujoco", &make_mujoco_plant},
};
static_assert(std::size(kFactories) == std::size(kPlants), "a plant in plant_names.hpp without a factory here");

constexpr bool same(const char* a, const char* b) { return *a == *b && (*a == '\0' || same(a + 1, b + 1)); }
constexpr bool in_order() {
  for (int i = 0; i < kNumPlants; ++i)
    if (!same(kFactories[i].name, kPlants[i].name)) return false;
  return true;
}
static_assert(in_order(), "kFactories must list the plants of plant_names.hpp in its order");

}  // namespace

std::unique_ptr<Plant> make_plant(const std::string& name, std::shared_ptr<const ComanModels> models,
                                  const PlantOptions& options) {
  for (const Factory& f : kFactories)
    if (name == f.name) return f.make(std::move(models), options);
  throw OptionsError("plant '" + name + "' is unknown; expected one of: " + plant_names());
}

}  // namespace coman::sim
