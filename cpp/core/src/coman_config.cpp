#include "coman/core/coman_config.hpp"

#include <cmath>
#include <filesystem>
#include <yaml-cpp/yaml.h>

#include "coman/core/errors.hpp"
#include "coman/core/yaml_fields.hpp"

namespace coman {

namespace {

using yaml_fields::child;
using yaml_fields::Ctx;
using yaml_fields::number;
using yaml_fields::text;


Vec6 drive_vector(const Ctx& c, const YAML::Node& v, const std::string& key) {
  if (!v.IsSequence())
    c.fail(key, "expected a list of " + std::to_string(kNumDrives) + " numbers > 0");
  if (v.size() != static_cast<std::size_t>(kNumDrives))
    c.fail(key, "expected " + std::to_string(kNumDrives) + " entries (one per drive), got " +
                    std::to_string(v.size()));
  Vec6 out;
  for (int i = 0; i < kNumDrives; ++i)
    out[i] = number(c, v[i], key + "[" + std::to_string(i) + "]", true);
  return out;
}

FootNames foot(const Ctx& c, const YAML::Node& n, const std::string& key) {
  FootNames f;
  f.foot = text(c, child(c, n, key, "foot"), key + ".foot");
  f.sole = text(c, child(c, n, key, "sole"), key + ".sole");
  f.ft_sensor = text(c, child(c, n, key, "ft_sensor"), key + ".ft_sensor");
  return f;
}

const char* kSeaKeys[] = {"stiffness_P", "motor_inertia_J", "motor_damping_D", "link_friction_N",
                          "voltage_to_torque_KVT"};

Vec6* sea_field(SeaParams& s, int i) {
  Vec6* f[] = {&s.P, &s.J, &s.D, &s.N, &s.KVT};
  return f[i];
}

}  // namespace

ComanConfig load_coman_config(const std::string& path, const std::string& variant) {
  Ctx c{path};
  const YAML::Node root = yaml_fields::load_yaml_file(path, "configuration file");
  if (!root || !root.IsMap()) throw ConfigError(path + ": expected a YAML mapping at top level");

  ComanConfig cfg;
  cfg.source = path;

  const YAML::Node robot = child(c, root, "", "robot");
  const std::string urdf = text(c, child(c, robot, "robot", "urdf"), "robot.urdf");
  cfg.robot.urdf_path = yaml_fields::resolve_path(path, urdf);
  cfg.robot.gravity = number(c, child(c, robot, "robot", "gravity"), "robot.gravity", true);
  const YAML::Node joints = child(c, robot, "robot", "joints");
  if (!joints.IsSequence() || joints.size() != static_cast<std::size_t>(kNumDrives))
    c.fail("robot.joints", "expected a list of " + std::to_string(kNumDrives) +
                               " joint names (LA LK LH RH RK RA)");
  for (int i = 0; i < kNumDrives; ++i)
    cfg.robot.joints[i] = text(c, joints[i], "robot.joints[" + std::to_string(i) + "]");
  cfg.robot.upper_body = text(c, child(c, robot, "robot", "upper_body"), "robot.upper_body");
  cfg.robot.left = foot(c, child(c, robot, "robot", "left"), "robot.left");
  cfg.robot.right = foot(c, child(c, robot, "robot", "right"), "robot.right");

  const YAML::Node sea = child(c, root, "", "sea");
  for (int i = 0; i < 5; ++i)
    *sea_field(cfg.sea, i) = drive_vector(c, child(c, sea, "sea", kSeaKeys[i]),
                                          std::string("sea.") + kSeaKeys[i]);
  cfg.sea.voltage_limit =
      number(c, child(c, sea, "sea", "voltage_limit"), "sea.voltage_limit", true);

  std::string chosen = variant;
  if (chosen.empty())
    chosen = text(c, child(c, root, "", "damping_variant"), "damping_variant");
  cfg.sea.variant = chosen;
  const YAML::Node variants = root["variants"];
  if (chosen != "default" || variants) {
    if (!variants || !variants.IsMap())
      c.fail("variants", "missing; needed for damping variant '" + chosen + "'");
    const YAML::Node v = variants[chosen];
    if (!v) {
      std::string names;
      for (const auto& kv : variants) names += (names.empty() ? "" : ", ") + kv.first.as<std::string>();
      c.fail("variants." + chosen, "unknown damping variant (available: " + names + ")");
    }
    if (v.IsMap()) {
      for (const auto& kv : v) {
        const std::string k = kv.first.as<std::string>();
        bool known = false;
        for (int i = 0; i < 5; ++i) {
          if (k == kSeaKeys[i]) {
            *sea_field(cfg.sea, i) = drive_vector(c, kv.second, "variants." + chosen + "." + k);
            known = true;
          }
        }
        if (!known) c.fail("variants." + chosen + "." + k, "not an actuator parameter");
      }
    } else if (!v.IsNull()) {
      c.fail("variants." + chosen, "expected a mapping of actuator parameters");
    }
  }
  return cfg;
}

}  // namespace coman
