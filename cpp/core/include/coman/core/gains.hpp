// The controller gains file (config/gains.yaml): a block per phase (DS, RSS, LSS) and per
// registered controller (A, B, C or any other, controller_registry.hpp), per drive.  The
// controllers DS lists are the file's; RSS and LSS list the same.  LSS may be given as
// `mirror`: its gains are RSS's with the drive order reversed (paper §5.2: "the mere
// rearrangement of the latter's gain matrices").  Validated on load: shapes, signs
// (K_m1, K_m2 > 0), finiteness, and no gain a controller does not use; errors name the file
// and the key.
#pragma once

#include <array>
#include <string>
#include <vector>

#include "coman/core/controller.hpp"
#include "coman/core/flexible_joint.hpp"

namespace coman {

// One controller's gains in every phase.
struct ControllerGains {
  std::string controller;              // its registered name
  std::array<PhaseGains, 3> phase{};   // by Phase (DS, LSS, RSS)
  bool lss_mirrored = false;           // LSS produced by mirroring RSS
};

struct GainSet {
  std::string source;
  std::vector<ControllerGains> controllers;   // in registration order
  // nullptr when the set has no gains for `name`.
  const ControllerGains* find(const std::string& name) const;
  // The gains of a controller in a phase; ConfigError naming the source when absent.
  const PhaseGains& get(Phase p, const std::string& controller) const;
  // Mutable access, adding the controller (zero gains) when absent: building a set in memory.
  PhaseGains& get(Phase p, const std::string& controller);
  ControllerGains& entry(const std::string& controller);
  const PhaseGains& get(Phase p, ControllerType c) const { return get(p, std::string(controller_name(c))); }
  PhaseGains& get(Phase p, ControllerType c) { return get(p, std::string(controller_name(c))); }
};

// Drive-order reversal: LSS drive h plays the role RSS drive 5 - h plays.
PhaseGains mirror_gains(const PhaseGains& g);

GainSet load_gains(const std::string& path);
// The rules load_gains applies to one block, for gains that arrive in memory (e.g. over
// LCM): finite, K_m1 and K_m2 > 0, and zero where controller c does not use a gain
// (controller_registry.hpp has the same for any registered controller).
// Returns "" when they hold, else what is wrong.
std::string check_phase_gains(ControllerType c, const PhaseGains& g);
// Writes a gain set in the same format (LSS written as `mirror` where it is one).
void save_gains(const GainSet& g, const std::string& path, const std::string& header_comment);

}  // namespace coman
