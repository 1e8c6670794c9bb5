// This build has no MuJoCo (its library and headers were not found when CMake configured:
// cmake/mujoco.cmake); the registry's "mujoco" entry says so.
#include "coman/sim/mujoco_plant.hpp"

namespace coman::sim {

std::string mujoco_version() { return ""; }

std::string mujoco_model_path(const ComanModels& models, const MujocoOptions& o) {
  if (!o.model.empty()) return o.model;
  return models.config.robot.urdf_path + " (as <stem>_mujoco.xml)";
}

std::unique_ptr<Plant> make_mujoco_plant(std::shared_ptr<const ComanModels>, const PlantOptions&) {
  throw OptionsError("plant 'mujoco': this build has no MuJoCo (libmujoco and its headers were not found when "
                     "CMake configured; scripts/setup installs them with the mujoco wheel of "
                     "python/requirements.txt)");
}

}  // namespace coman::sim
