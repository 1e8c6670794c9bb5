#include "coman/hal/calibration.hpp"

#include <cmath>
#include <utility>

namespace coman::hal {

namespace {
constexpr double kMaxOffset = 1.5707963267948966;   // rad: a quarter turn
}

std::string Calibration::check(double max_ft_force, double max_ft_torque) const {
  for (int i = 0; i < kNumDrives; ++i) {
    for (const auto& [name, v] : {std::pair<const char*, double>{"link_offset", link_offset[i]},
                                  {"motor_offset", motor_offset[i]}})
      if (!(std::abs(v) <= kMaxOffset))
        return std::string(name) + "[" + std::to_string(i) + "] (" + kDriveNames[i] + "): " + std::to_string(v) +
               " rad, expected a finite offset within a quarter turn (|offset| <= pi/2)";
  }
  for (int i = 0; i < 6; ++i) {
    const double lim = i < 3 ? max_ft_force : max_ft_torque;
    for (const auto& [name, v] : {std::pair<const char*, double>{"ft_bias_left", ft_bias_left[i]},
                                  {"ft_bias_right", ft_bias_right[i]}})
      if (!(std::abs(v) <= lim))
        return std::string(name) + "[" + std::to_string(i) + "]: " + std::to_string(v) +
               ", expected a finite bias within the sensor range (limits.max_ft_" + (i < 3 ? "force" : "torque") +
               " = " + std::to_string(lim) + ")";
  }
  return "";
}

}  // namespace coman::hal
