#include "coman/core/gains.hpp"

#include <cmath>
#include <fstream>
#include <iomanip>
#include <sstream>
#include <yaml-cpp/yaml.h>

#include "coman/core/controller_registry.hpp"
#include "coman/core/errors.hpp"
#include "coman/core/yaml_fields.hpp"

namespace coman {

namespace {

const char* kPhases[] = {"DS", "LSS", "RSS"};
const char* kKeys[] = {"K_m1", "K_m2", "K_j1", "K_j2"};

Vec6* field(PhaseGains& g, int k) {
  Vec6* f[] = {&g.K_m1, &g.K_m2, &g.K_j1, &g.K_j2};
  return f[k];
}

bool used(const ControllerInfo& c, int key) {
  const unsigned bits[] = {kUsesKm1, kUsesKm2, kUsesKj1, kUsesKj2};
  return (c.uses & bits[key]) != 0;
}

[[noreturn]] void fail(const std::string& file, const std::string& key, const std::string& what) {
  throw ConfigError(file + ": " + key + ": " + what);
}

Vec6 vec6(const std::string& file, const YAML::Node& n, const std::string& key, bool positive) {
  if (!n.IsSequence() || n.size() != static_cast<std::size_t>(kNumDrives))
    fail(file, key, "expected a list of 6 numbers (drive order LA LK LH RH RK RA)" +
                        std::string(n.IsSequence() ? ", got " + std::to_string(n.size()) + " entries" : ""));
  Vec6 v;
  for (int i = 0; i < kNumDrives; ++i) {
    const std::string k = key + "[" + std::to_string(i) + "]";
    try {
      v[i] = n[i].as<double>();
    } catch (const YAML::Exception&) {
      fail(file, k, "expected a number");
    }
    if (!std::isfinite(v[i])) fail(file, k, "expected a finite number");
    if (positive && !(v[i] > 0.0)) fail(file, k, "expected a gain > 0 (positive definite), got " + std::to_string(v[i]));
  }
  return v;
}

PhaseGains block(const std::string& file, const YAML::Node& n, const std::string& key, const ControllerInfo& ctrl) {
  if (!n.IsMap()) fail(file, key, "expected a mapping of gains");
  for (const auto& kv : n) {
    const std::string k = kv.first.as<std::string>();
    int idx = -1;
    for (int i = 0; i < 4; ++i)
      if (k == kKeys[i]) idx = i;
    if (idx < 0) fail(file, key + "." + k, "unknown gain (K_m1, K_m2, K_j1, K_j2)");
    if (!used(ctrl, idx))
      fail(file, key + "." + k, "controller " + ctrl.name + " does not use this gain");
  }
  PhaseGains g;
  for (int i = 0; i < 4; ++i) {
    if (!used(ctrl, i)) continue;
    const YAML::Node v = n[kKeys[i]];
    if (!v) fail(file, key + "." + kKeys[i], "missing (required)");
    *field(g, i) = vec6(file, v, key + "." + kKeys[i], i <= 1);
  }
  if (ctrl.check)
    if (const std::string why = ctrl.check(g); !why.empty()) fail(file, key, why);
  return g;
}

}  // namespace

std::string check_phase_gains(ControllerType c, const PhaseGains& g) {
  return check_phase_gains(*find_controller(static_cast<int>(c)), g);
}

const ControllerGains* GainSet::find(const std::string& name) const {
  for (const ControllerGains& c : controllers)
    if (c.controller == name) return &c;
  return nullptr;
}

const PhaseGains& GainSet::get(Phase p, const std::string& name) const {
  const ControllerGains* c = find(name);
  if (!c) throw ConfigError((source.empty() ? "gains" : source) + ": no gains for controller " + name);
  return c->phase[static_cast<int>(p)];
}

ControllerGains& GainSet::entry(const std::string& name) {
  for (ControllerGains& c : controllers)
    if (c.controller == name) return c;
  controllers.push_back(ControllerGains{name, {}, false});
  return controllers.back();
}

PhaseGains& GainSet::get(Phase p, const std::string& name) { return entry(name).phase[static_cast<int>(p)]; }

PhaseGains mirror_gains(const PhaseGains& g) {
  PhaseGains m;
  m.K_m1 = g.K_m1.reverse();
  m.K_m2 = g.K_m2.reverse();
  m.K_j1 = g.K_j1.reverse();
  m.K_j2 = g.K_j2.reverse();
  return m;
}

GainSet load_gains(const std::string& path) {
  const YAML::Node root = yaml_fields::load_yaml_file(path, "gains file");
  if (!root.IsMap()) throw ConfigError(path + ": expected a mapping with DS, RSS, LSS");
  for (const auto& kv : root) {
    const std::string k = kv.first.as<std::string>();
    if (k != "DS" && k != "LSS" && k != "RSS")
      fail(path, k, "unknown phase (expected DS, RSS, LSS)");
  }
  for (const char* p : kPhases)
    if (!root[p]) fail(path, p, "missing (required)");
  // The file's controllers: those DS lists, each a registered one.
  const YAML::Node ds = root["DS"];
  if (!ds.IsMap() || ds.size() == 0) fail(path, "DS", "expected a mapping of controllers (" + registered_controller_names() + ")");
  for (const auto& kv : ds) {
    const std::string k = kv.first.as<std::string>();
    if (!find_controller(k))
      fail(path, "DS." + k, "unknown controller (expected " + registered_controller_names() + ")");
  }
  GainSet gs;
  gs.source = path;
  for (const ControllerInfo* ci : registered_controllers())
    if (ds[ci->name]) gs.entry(ci->name);
  for (int p : {0, 2, 1}) {   // DS, RSS, then LSS (which may mirror RSS)
    const YAML::Node ph = root[kPhases[p]];
    const bool mirror_all = ph.IsScalar() && ph.as<std::string>() == "mirror";
    if (!ph.IsMap() && !mirror_all) fail(path, kPhases[p], "expected a mapping or 'mirror'");
    if (mirror_all && p != 1) fail(path, kPhases[p], "only LSS can be 'mirror' (of RSS)");
    if (!mirror_all)
      for (const auto& kv : ph) {
        const std::string k = kv.first.as<std::string>();
        if (!gs.find(k))
          fail(path, std::string(kPhases[p]) + "." + k,
               find_controller(k) ? "not in DS (every phase lists the same controllers)"
                                  : "unknown controller (expected " + registered_controller_names() + ")");
      }
    for (ControllerGains& cg : gs.controllers) {
      const ControllerInfo& ci = *find_controller(cg.controller);
      const std::string key = std::string(kPhases[p]) + "." + ci.name;
      if (mirror_all) {
        cg.phase[p] = mirror_gains(cg.phase[2]);
        cg.lss_mirrored = true;
        continue;
      }
      const YAML::Node b = ph[ci.name];
      if (!b) fail(path, key, "missing (required)");
      if (p == 1 && b.IsScalar() && b.as<std::string>() == "mirror") {
        cg.phase[p] = mirror_gains(cg.phase[2]);
        cg.lss_mirrored = true;
        continue;
      }
      cg.phase[p] = block(path, b, key, ci);
    }
  }
  return gs;
}

void save_gains(const GainSet& g, const std::string& path, const std::string& header) {
  std::ostringstream o;
  o << std::setprecision(10);
  std::istringstream hs(header);
  for (std::string line; std::getline(hs, line);) o << "# " << line << "\n";
  o << "# Per drive, drive order LA LK LH RH RK RA.  K_m1, K_j1 in V/rad; K_m2, K_j2 in V s/rad.\n";
  auto vec = [&](const Vec6& v) {
    o << "[";
    for (int i = 0; i < 6; ++i) o << (i ? ", " : "") << v[i];
    o << "]";
  };
  for (int p : {0, 2, 1}) {
    o << kPhases[p] << ":\n";
    for (const ControllerGains& cg : g.controllers) {
      const ControllerInfo& ci = controller_or_throw(cg.controller, path + ": controller");
      o << "  " << ci.name << ":";
      if (p == 1 && cg.lss_mirrored) {
        o << " mirror\n";
        continue;
      }
      o << "\n";
      PhaseGains pg = cg.phase[p];
      for (int k = 0; k < 4; ++k) {
        if (!used(ci, k)) continue;
        o << "    " << kKeys[k] << ": ";
        vec(*field(pg, k));
        o << "\n";
      }
    }
  }
  std::ofstream f(path);
  if (!f) throw ConfigError(path + ": cannot write gains file");
  f << o.str();
}

}  // namespace coman
