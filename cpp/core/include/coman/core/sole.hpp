// The sole polygon of each foot in the sagittal plane, about the ankle axis along the foot:
// the paper's 140 mm support (§5.1, Fig. 4), 50 mm behind the ankle and 90 mm ahead (the
// CAD sole is -0.07 / +0.13).  The one definition: the CoP estimate, the switching
// condition, the CoP layer, the configuration's checks, the plants' contact points and the
// Python tools (coman._core.SOLE_HEEL_X / SOLE_TOE_X) all take it from here.
#pragma once

namespace coman {

inline constexpr double kSoleHeelX = -0.05;   // m
inline constexpr double kSoleToeX = 0.09;     // m

}  // namespace coman
