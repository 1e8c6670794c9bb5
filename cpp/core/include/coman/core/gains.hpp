// The controller gains file (config/gains.yaml): a block per phase (DS, RSS, LSS) and per
// controller (A, B, C), per drive.  LSS may be given as `mirror`: its gains are RSS's with
// the drive order reversed (paper §5.2: "the mere rearrangement of the latter's gain
// matrices").  Validated on load: shapes, signs (K_m1, K_m2 > 0), finiteness, and no gain
// a controller does not use; errors name the file and the key.
#pragma once

#include <array>
#include <string>

#include "coman/core/controller.hpp"
#include "coman/core/flexible_joint.hpp"

namespace coman {

struct GainSet {
  std::string source;
  // [phase][controller]
  std::array<std::array<PhaseGains, 3>, 3> gains{};
  std::array<bool, 3> lss_mirrored{};   // per controller: LSS produced by mirroring RSS
  const PhaseGains& get(Phase p, ControllerType c) const {
    return gains[static_cast<int>(p)][static_cast<int>(c)];
  }
  PhaseGains& get(Phase p, ControllerType c) {
    return gains[static_cast<int>(p)][static_cast<int>(c)];
  }
};

// Drive-order reversal: LSS drive h plays the role RSS drive 5 - h plays.
PhaseGains mirror_gains(const PhaseGains& g);

GainSet load_gains(const std::string& path);
// The rules load_gains applies to one block, for gains that arrive in memory (e.g. over
// LCM): finite, K_m1 and K_m2 > 0, and zero where controller c does not use a gain.
// Returns "" when they hold, else what is wrong.
std::string check_phase_gains(ControllerType c, const PhaseGains& g);
// Writes a gain set in the same format (LSS written as `mirror` where it is one).
void save_gains(const GainSet& g, const std::string& path, const std::string& header_comment);

}  // namespace coman
