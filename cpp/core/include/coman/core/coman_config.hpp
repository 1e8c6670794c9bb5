// The robot/actuator configuration file (config/coman.yaml), parsed once and validated
// field by field.  Every error names the file and the key and says what was expected.
#pragma once

#include <array>
#include <string>

#include "coman/core/types.hpp"

namespace coman {

// Series-elastic actuator parameters per drive, referred to the link side (eqs. 1-4).
struct SeaParams {
  Vec6 P = Vec6::Zero();    // passive joint stiffness, Nm/rad
  Vec6 J = Vec6::Zero();    // motor + gear inertia, kg m^2
  Vec6 D = Vec6::Zero();    // motor damping incl. back-EMF, Nm s/rad
  Vec6 N = Vec6::Zero();    // link friction, Nm s/rad
  Vec6 KVT = Vec6::Zero();  // voltage-to-torque gain, Nm/V
  double voltage_limit = 24.0;   // V, symmetric saturation
  std::string variant;      // damping variant in use
};

struct FootNames {
  std::string foot, sole, ft_sensor;
};

struct RobotConfig {
  std::string urdf_path;                         // resolved against the config file
  double gravity = 9.81;                         // m/s^2
  std::array<std::string, kNumDrives> joints;    // drive order: LA LK LH RH RK RA
  std::string upper_body;
  FootNames left, right;
};

struct ComanConfig {
  std::string source;   // the YAML file
  RobotConfig robot;
  SeaParams sea;
};

// variant: empty = the file's `damping_variant`.
ComanConfig load_coman_config(const std::string& path, const std::string& variant = "");

}  // namespace coman
