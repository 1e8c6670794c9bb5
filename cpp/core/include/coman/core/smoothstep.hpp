#pragma once
// The cubic smoothstep 3 s^2 - 2 s^3 on s clamped to [0, 1]: 0 -> 1 with zero rate at both
// ends (the DS load share's move, the gain blend's ramps).
#include <algorithm>

namespace coman {

inline double smoothstep(double s) {
  s = std::clamp(s, 0.0, 1.0);
  return s * s * (3.0 - 2.0 * s);
}

}  // namespace coman
