// One sample of everything COMAN's sagittal sensors report, in the drive order
// LA LK LH RH RK RA.  The single definition shared by the plant, the HAL, the controllers
// and the daemon (the LCM joint-state and force/torque messages convert to and from it).
#pragma once

#include <cstdint>

#include "coman/core/types.hpp"

namespace coman {

using Wrench = Eigen::Matrix<double, 6, 1>;   // [fx fy fz tx ty tz]: N, Nm

struct SensorFrame {
  std::int64_t utime = 0;          // time of the sample, microseconds
  std::int64_t seq = 0;            // sample counter, +1 per frame
  Vec6 q = Vec6::Zero();           // link positions, rad
  Vec6 qdot = Vec6::Zero();        // link velocities, rad/s
  Vec6 theta = Vec6::Zero();       // motor positions referred to the link side, rad
  Vec6 theta_dot = Vec6::Zero();   // motor velocities, rad/s
  Vec6 tau = Vec6::Zero();         // joint torque P (theta - q), Nm
  // Foot force/torque at each FT sensor frame (0.065 m below the ankle), in the foot frame.
  // Sagittal model: fx, fz and ty carry the physics; fy, tx, tz are zero.
  Wrench ft_left = Wrench::Zero();
  Wrench ft_right = Wrench::Zero();
  // The driver's latched faults (coman/hal/hal.hpp DriverFault bits; 0: none), carried with
  // the sample as libfranka's RobotState carries its errors.  Not a sensor value.
  std::uint32_t driver_faults = 0;

  bool all_finite() const {
    return q.allFinite() && qdot.allFinite() && theta.allFinite() && theta_dot.allFinite() &&
           tau.allFinite() && ft_left.allFinite() && ft_right.allFinite();
  }
};

// Index of each drive in a 6-vector.
enum Drive : int { kLA = 0, kLK = 1, kLH = 2, kRH = 3, kRK = 4, kRA = 5 };
inline constexpr const char* kDriveNames[kNumDrives] = {"LA", "LK", "LH", "RH", "RK", "RA"};

}  // namespace coman
