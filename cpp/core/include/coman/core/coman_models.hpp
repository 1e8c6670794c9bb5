// The three models of the paper's Table 1 (DS, LSS, RSS), built from one URDF and one
// actuator configuration.  Constant after loading; every algorithm takes a PlanarData
// workspace of its own.
#pragma once

#include <memory>
#include <string>

#include "coman/core/coman_config.hpp"
#include "coman/core/flexible_joint.hpp"
#include "coman/core/robot_description.hpp"

namespace coman {

struct ComanModels {
  ComanConfig config;
  RobotDescription robot;
  FlexibleJointModel ds;    // 3 DOF, both legs lumped, 6 drives (eqs. 3-5)
  FlexibleJointModel lss;   // 6 DOF, left foot on the ground (eqs. 1-2)
  FlexibleJointModel rss;   // 6 DOF, right foot on the ground

  const FlexibleJointModel& model(Phase p) const {
    return p == Phase::DS ? ds : (p == Phase::LSS ? lss : rss);
  }
};

// Loads config/coman.yaml (and the URDF it names) and builds the three models.  Checks that
// the two legs are sagittal mirror images (the DS lumping and the LSS/RSS mirror rely on
// it).  Throws ConfigError / ModelError with the file and the field.
std::shared_ptr<const ComanModels> load_coman_models(const std::string& config_path,
                                                     const std::string& damping_variant = "");

// Builds from an already parsed configuration and description (used by tests that edit
// them in memory).
std::shared_ptr<const ComanModels> build_coman_models(const ComanConfig& config,
                                                      const RobotDescription& robot);

}  // namespace coman
