// A walking trajectory written by `coman trajectory` (docs/trajectory.md): CSV with '#'
// comment lines, one header line, then one row per sample at a fixed rate:
//   t,phase,q_LA..q_RA,qd_LA..,qdd_..,q3_..,q4_..,com_x,com_z,zmp_x,left_sole_x,right_sole_x,
//   left_sole_z,right_sole_z
// Loaded once before the loop starts (the only allocation), sampled without allocation.
#pragma once

#include <string>
#include <vector>

#include "coman/core/flexible_joint.hpp"
#include "coman/core/reference.hpp"

namespace coman::daemon {

struct TrajectorySample {
  double t = 0.0;
  Phase phase = Phase::DS;
  JointReference ref;
  double com_x = 0.0, zmp_x = 0.0, left_sole_x = 0.0, right_sole_x = 0.0;
};

struct PhaseSwitch {
  double t_d = 0.0;      // the trajectory-defined switching time (eq. 26)
  Phase from = Phase::DS, to = Phase::DS;
};

class Trajectory {
 public:
  // Throws std::runtime_error naming the file, line and column on any problem.
  static Trajectory load(const std::string& path);
  // The same, and every row's positions q_* inside [lower, upper] (drive order, rad): a
  // trajectory is a stream of references and may not put a joint where a streamed
  // joint_reference_t may not (inbound.hpp).
  static Trajectory load(const std::string& path, const Vec6& lower, const Vec6& upper);
  bool empty() const { return samples_.empty(); }
  double duration() const { return samples_.empty() ? 0.0 : samples_.back().t; }
  double dt() const { return dt_; }
  // The sample at or just before t (clamped to the ends).
  const TrajectorySample& at(double t) const;
  const std::vector<PhaseSwitch>& switches() const { return switches_; }
  const std::string& source() const { return source_; }

 private:
  std::string source_;
  std::vector<TrajectorySample> samples_;
  std::vector<PhaseSwitch> switches_;
  double dt_ = 1e-3;
};

}  // namespace coman::daemon
