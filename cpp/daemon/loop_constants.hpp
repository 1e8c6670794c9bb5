// The loop's tuning constants that are not configuration (docs/daemon.md explains each):
// one place, named after what they shape.
#pragma once

namespace coman::daemon::loop_constants {

// CoP speed for the switching condition (eq. 27): first-order filtered derivative ...
inline constexpr double kCopSpeedFilterTime = 0.02;      // s
// ... and its bound, a maximum that decays over this time.
inline constexpr double kCopSpeedBoundDecayTime = 0.5;   // s
// Below this fraction of the robot's weight on the feet there is no CoP to estimate.
inline constexpr double kMinCopLoadFraction = 0.02;
// walk.switch_instant least_jump: a switch waits while its raw jump is within this of the
// least seen in its window (V); past it the least has gone by and the switch happens.
inline constexpr double kLeastJumpRise = 0.1;
// walk.ds_feedforward whole_body: a double support with no switch after it (the end of a
// walk, a walk on a streamed reference) moves the load to half on each foot in this time.
inline constexpr double kDsShareSettleTime = 0.5;        // s

}  // namespace coman::daemon::loop_constants
