// Centre of pressure from the two foot force/torque sensors (paper §5.1) and the
// switching condition of eqs. (24)-(27).
//
// Each sensor reports the ground reaction on its foot, in the foot frame, with the moment
// about the sensor point S.  Rotated to the world (foot pitch phi), the CoP of that foot on
// the ground plane z = 0 is
//     x_cop = S_x - (tau_y + S_z F_x) / F_z          ((r x F)_y = r_z F_x - r_x F_z)
// and the robot's CoP is the vertical-force-weighted mean of the loaded feet.  World frame:
// the phase model's, origin on the ground under the support ankle.
#pragma once

#include <limits>

#include "coman/core/flexible_joint.hpp"
#include "coman/core/sensor_frame.hpp"
#include "coman/core/sole.hpp"

namespace coman {

struct CopEstimate {
  double x = std::numeric_limits<double>::quiet_NaN();   // m, world
  double left_x = std::numeric_limits<double>::quiet_NaN(), right_x = left_x;
  double fz_left = 0.0, fz_right = 0.0;                  // N, world vertical
  bool left_loaded = false, right_loaded = false;
  bool valid = false;
};

// q_model: the phase model's link coordinates.  min_fz: a foot carrying less is unloaded.
// In double support (feet together) both sensors sit at the left sensor's pose.
CopEstimate estimate_cop(const FlexibleJointModel& fm, PlanarData& data, const SensorFrame& s,
                         const VecN& q_model, double min_fz = 10.0);

// Support polygon along x (sole points heel..toe about each loaded ankle).
struct SupportPolygon {
  double heel = kSoleHeelX, toe = kSoleToeX;   // m, about the ankle (sole.hpp)
};

// Eqs. (24)-(27): distance of the CoP to the polygon edge eps (24), a bound on the CoP speed
// v_CoP (25), the switching-time error t_s (26); the condition t_s v_CoP < alpha_CoP eps (27)
// is reported as the margin alpha_CoP eps - t_s v_CoP (> 0: satisfied).
struct SwitchingCondition {
  double alpha_cop = 0.5;   // 0 < alpha_CoP < 1, conservativeness
  static double edge_distance(double cop_x, double lo, double hi) {
    return std::min(cop_x - lo, hi - cop_x);   // negative outside
  }
  double margin(double eps, double v_cop, double t_s) const { return alpha_cop * eps - t_s * v_cop; }
};

}  // namespace coman
