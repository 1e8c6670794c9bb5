#include "imperfections_config.hpp"

#include <stdexcept>
#include <yaml-cpp/yaml.h>

#include "coman/core/yaml_fields.hpp"
#include "coman/sim/plant.hpp"

namespace coman::daemon {

sim::Imperfections load_imperfections(const std::string& spec, long long seed) {
  const std::uint64_t s = seed >= 0 ? static_cast<std::uint64_t>(seed) : 1u;
  if (spec == "none" || spec == "paper-like") return sim::imperfections_preset(spec, s);
  namespace yf = yaml_fields;
  const yf::Ctx c{spec};
  const YAML::Node root = yf::load_yaml_file(spec, "imperfections file (or a preset: none, paper-like)");
  const YAML::Node b = yf::child(c, root, "", "imperfections");
  if (!b.IsMap()) c.fail("imperfections", "expected a mapping");
  sim::Imperfections imp;
  if (b["preset"]) {
    const std::string p = yf::text(c, b["preset"], "imperfections.preset");
    if (p != "none" && p != "paper-like")
      c.fail("imperfections.preset", "expected none or paper-like, got '" + p + "'");
    imp = sim::imperfections_preset(p, 1);
  }
  std::string fields;
  for (const auto& f : sim::imperfection_fields()) fields += " " + f;
  for (const auto& kv : b) {
    const std::string k = kv.first.as<std::string>();
    if (k == "preset") continue;
    const std::string key = "imperfections." + k;
    double v = 0.0;
    if (k == "encoder_quantisation") v = yf::boolean(c, kv.second, key) ? 1.0 : 0.0;
    else v = yf::number(c, kv.second, key);
    try {
      if (!sim::set_imperfection(imp, k, v)) c.fail(key, "unknown field (expected preset" + fields + ")");
    } catch (const sim::OptionsError& e) {
      c.fail(key, e.what());
    }
  }
  if (seed >= 0) imp.seed = s;
  try {
    sim::validate(imp);
  } catch (const sim::OptionsError& e) {
    throw std::runtime_error(spec + ": " + e.what());
  }
  return imp;
}

}  // namespace coman::daemon
