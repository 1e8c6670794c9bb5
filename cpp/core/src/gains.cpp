#include "coman/core/gains.hpp"

#include <cmath>
#include <fstream>
#include <iomanip>
#include <sstream>
#include <yaml-cpp/yaml.h>

#include "coman/core/errors.hpp"
#include "coman/core/yaml_fields.hpp"

namespace coman {

namespace {

const char* kPhases[] = {"DS", "LSS", "RSS"};
const char* kCtrl[] = {"A", "B", "C"};
const char* kKeys[] = {"K_m1", "K_m2", "K_j1", "K_j2"};

Vec6* field(PhaseGains& g, int k) {
  Vec6* f[] = {&g.K_m1, &g.K_m2, &g.K_j1, &g.K_j2};
  return f[k];
}

bool used(int ctrl, int key) {
  if (key <= 1) return true;                 // K_m1, K_m2: every controller
  if (key == 2) return ctrl == 1;            // K_j1: B only
  return ctrl <= 1;                          // K_j2: A and B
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

PhaseGains block(const std::string& file, const YAML::Node& n, const std::string& key, int ctrl) {
  if (!n.IsMap()) fail(file, key, "expected a mapping of gains");
  for (const auto& kv : n) {
    const std::string k = kv.first.as<std::string>();
    int idx = -1;
    for (int i = 0; i < 4; ++i)
      if (k == kKeys[i]) idx = i;
    if (idx < 0) fail(file, key + "." + k, "unknown gain (K_m1, K_m2, K_j1, K_j2)");
    if (!used(ctrl, idx))
      fail(file, key + "." + k, std::string("controller ") + kCtrl[ctrl] + " does not use this gain");
  }
  PhaseGains g;
  for (int i = 0; i < 4; ++i) {
    if (!used(ctrl, i)) continue;
    const YAML::Node v = n[kKeys[i]];
    if (!v) fail(file, key + "." + kKeys[i], "missing (required)");
    *field(g, i) = vec6(file, v, key + "." + kKeys[i], i <= 1);
  }
  return g;
}

}  // namespace

std::string check_phase_gains(ControllerType c, const PhaseGains& g) {
  const int ctrl = static_cast<int>(c);
  if (!g.K_m1.allFinite() || !g.K_m2.allFinite() || !g.K_j1.allFinite() || !g.K_j2.allFinite())
    return "gains must be finite";
  for (int i = 0; i < kNumDrives; ++i) {
    if (!(g.K_m1[i] > 0)) return "K_m1 must be > 0 (positive definite)";
    if (!(g.K_m2[i] > 0)) return "K_m2 must be > 0 (positive definite)";
    if (!used(ctrl, 2) && g.K_j1[i] != 0.0) return "K_j1 must be 0 for controllers A and C";
    if (!used(ctrl, 3) && g.K_j2[i] != 0.0) return "K_j2 must be 0 for controller C";
  }
  return "";
}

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
  GainSet gs;
  gs.source = path;
  for (int p : {0, 2, 1}) {   // DS, RSS, then LSS (which may mirror RSS)
    const YAML::Node ph = root[kPhases[p]];
    if (!ph) fail(path, kPhases[p], "missing (required)");
    const bool mirror_all = ph.IsScalar() && ph.as<std::string>() == "mirror";
    if (ph.IsScalar() && !mirror_all) fail(path, kPhases[p], "expected a mapping or 'mirror'");
    if (mirror_all && p != 1) fail(path, kPhases[p], "only LSS can be 'mirror' (of RSS)");
    for (int c = 0; c < 3; ++c) {
      const std::string key = std::string(kPhases[p]) + "." + kCtrl[c];
      if (mirror_all) {
        gs.gains[p][c] = mirror_gains(gs.gains[2][c]);
        gs.lss_mirrored[c] = true;
        continue;
      }
      const YAML::Node b = ph[kCtrl[c]];
      if (!b) fail(path, key, "missing (required)");
      if (p == 1 && b.IsScalar() && b.as<std::string>() == "mirror") {
        gs.gains[p][c] = mirror_gains(gs.gains[2][c]);
        gs.lss_mirrored[c] = true;
        continue;
      }
      gs.gains[p][c] = block(path, b, key, c);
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
    for (int c = 0; c < 3; ++c) {
      o << "  " << kCtrl[c] << ":";
      if (p == 1 && g.lss_mirrored[c]) {
        o << " mirror\n";
        continue;
      }
      o << "\n";
      PhaseGains pg = g.gains[p][c];
      for (int k = 0; k < 4; ++k) {
        if (!used(c, k)) continue;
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
