#include "gain_bounds.hpp"

#include <cstdio>

namespace coman::daemon {

namespace {
std::string outside(const char* name, int i, double v, const DaemonConfig::Bounds& b) {
  char buf[160];
  std::snprintf(buf, sizeof buf, "%s[%d] = %g outside gain_bounds.%s [%g, %g]", name, i, v, name, b.lo, b.hi);
  return buf;
}
}  // namespace

std::string check_gain_bounds(const PhaseGains& g, const DaemonConfig& cfg) {
  const struct {
    const char* name;
    const Vec6& v;
    const DaemonConfig::Bounds& b;
  } gains[] = {{"K_m1", g.K_m1, cfg.bound_K_m1}, {"K_m2", g.K_m2, cfg.bound_K_m2},
               {"K_j1", g.K_j1, cfg.bound_K_j1}, {"K_j2", g.K_j2, cfg.bound_K_j2}};
  for (const auto& k : gains)
    for (int i = 0; i < kNumDrives; ++i)
      if (!(k.v[i] >= k.b.lo && k.v[i] <= k.b.hi)) return outside(k.name, i, k.v[i], k.b);
  return "";
}

std::string check_gain_bounds(const GainSet& g, const DaemonConfig& cfg) {
  static const char* phases[] = {"DS", "LSS", "RSS"};
  for (int p = 0; p < 3; ++p)
    for (const ControllerGains& c : g.controllers) {
      const std::string why = check_gain_bounds(c.phase[p], cfg);
      if (!why.empty()) return std::string(phases[p]) + "." + c.controller + ": " + why;
    }
  return "";
}

}  // namespace coman::daemon
