// The configured bounds on controller gains (daemon.yaml gain_bounds): a gains file or a
// gains_update_t outside them is refused, naming the gain, the drive and the bound.  The
// sign and shape rules live in coman_core (check_phase_gains); these bounds are the
// deployment's own limit on what an operator may load into a running robot.
#pragma once

#include <string>

#include "coman/core/gains.hpp"
#include "daemon_config.hpp"

namespace coman::daemon {

// "" when every gain of g lies within the bounds of cfg, else what is wrong, e.g.
// "K_m1[2] = 1e+06 outside gain_bounds.K_m1 [0, 400]".
std::string check_gain_bounds(const PhaseGains& g, const DaemonConfig& cfg);
// Every block of a gain set; "" or "DS.B: K_m1[2] = ... outside ...".
std::string check_gain_bounds(const GainSet& g, const DaemonConfig& cfg);

}  // namespace coman::daemon
