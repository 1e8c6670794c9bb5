// The registry of plants: adding a plant is one entry here (and its own files).
#include "coman/sim/plant_registry.hpp"

#include "coman/sim/contact_plant.hpp"
#include "coman/sim/mujoco_plant.hpp"
#include "coman/sim/reduced_plant.hpp"

namespace coman::sim {

namespace {

template <class P>
std::unique_ptr<Plant> make(std::shared_ptr<const ComanModels> models, const PlantOptions& o) {
  return std::make_unique<P>(std::move(models), o);
}

}  // namespace

const std::vector<PlantInfo>& plant_registry() {
  static const std::vector<PlantInfo> r = {
      {"reduced", "the paper's switched DS/LSS/RSS flexible-joint models, support foot bolted down", false,
       &make<ReducedPlant>},
      {"contact", "planar floating base on compliant heel/toe contacts with Coulomb friction", true,
       &make<ContactPlant>},
      {"mujoco", "the same SEA drives on MuJoCo's rigid bodies and soft contacts (generated MJCF)", true,
       &make_mujoco_plant},
  };
  return r;
}

const PlantInfo* find_plant(const std::string& name) {
  for (const PlantInfo& p : plant_registry())
    if (name == p.name) return &p;
  return nullptr;
}

std::string plant_names(const char* sep) {
  std::string s;
  for (const PlantInfo& p : plant_registry()) {
    if (!s.empty()) s += sep;
    s += p.name;
  }
  return s;
}

std::unique_ptr<Plant> make_plant(const std::string& name, std::shared_ptr<const ComanModels> models,
                                  const PlantOptions& options) {
  const PlantInfo* p = find_plant(name);
  if (!p) throw OptionsError("plant '" + name + "' is unknown; expected one of: " + plant_names());
  return p->make(std::move(models), options);
}

}  // namespace coman::sim
