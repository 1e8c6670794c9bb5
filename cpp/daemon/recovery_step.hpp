// A recovery step in balance mode (docs/daemon.md, "Recovery step"; docs/experiments.md,
// "Pushes"): when the capture point xi = x + xdot / omega leaves the support polygon by a
// margin, no CoP inside it can stop the CoM (Pratt, Carff, Drakunov, Goswami 2006, "Capture
// point: a step toward humanoid push recovery", Humanoids), so the robot takes one step: the
// left foot carries it (single support, LSS), the right foot swings to where the capture
// point will be at touchdown,
//     xi(T) = p + (xi_0 - p) e^(omega T)        (LIP, CoP p held on the stance toe),
// clamped to [min_length, max_length], along a quintic in x with an early lift bump in z, while the
// hip moves to the middle of the new stance; touchdown (the swing foot loaded, as the walk's
// SS -> DS switch) ends it in double support with the feet apart.  The joint references are
// the two-link leg solution of trajectory.py's Kinematics (trunk upright, soles flat).
// Nothing here allocates after construction.
#pragma once

#include <algorithm>
#include <memory>

#include "coman/core/flexible_joint.hpp"
#include "coman/core/planar_dynamics.hpp"
#include "coman/core/reference.hpp"

namespace coman::daemon {

// How long the measured CoP has sat on one edge of the sole (within RecoveryStep::kPinBand):
// the foot rolling about it.  Hysteresis: bounces off the edge shorter than kGap (the foot
// chattering on it) do not end the pin; off it for longer, the time restarts.
// peak: the largest value passed to update() since the pin began (the capture point towards
// that edge, sign-flipped for the heel).  The flat-foot capture point is right while the sole
// is flat and reads low once the foot rolls about the edge (the joints no longer see the body's
// rotation; no IMU), so the trigger takes the largest value of the pin, not the current one.
struct EdgePin {
  static constexpr double kGap = 0.02;   // s
  static constexpr double kNone = -1e9;
  double on_s = 0.0, off_s = 0.0, peak = kNone;
  void update(bool on, double dt, double value = kNone) {
    const bool fresh = on_s <= 0.0;
    off_s = on ? 0.0 : off_s + dt;
    on_s = on ? on_s + dt : off_s > kGap ? 0.0 : on_s;
    peak = on_s <= 0.0 ? kNone : fresh ? value : std::max(peak, value);
  }
  void reset() {
    on_s = off_s = 0.0;
    peak = kNone;
  }
};

struct RecoveryStepConfig {
  bool enabled = false;          // balance.recovery_step
  double trigger_margin = -0.02;   // m, the capture point beyond the polygon's edge by this (< 0: before it)
  double time = 0.3;             // s, the swing
  double min_length = 0.15;      // m, ankle to ankle
  double max_length = 0.2;       // m
  double height = 0.05;          // m, the swing foot's lift
  // The trigger also needs the measured CoP pinned on that edge (within kPinBand) for this long
  // (the foot rolling: in-place balance is failing); 0: the capture point alone decides.
  double pin_time = 0.0;         // s, cop_feedback.step_pin_time
  // The swing time stretched so that no drive's reference rate exceeds this (rad/s; 0: off),
  // cop_feedback.step_max_rate: the drives' no-load speed at 24 V is K_VT V / D = 5.8 rad/s
  // (config/coman.yaml), and a reference faster than about that saturates them.
  double max_rate = 0.0;
  // > 0: the swing foot's lift made by the swing knee instead (rad, cop_feedback.step_knee_lift):
  // the knee bends this much beyond the ground-level leg's knee at mid-swing, k_lift sin^2(pi s),
  // and the sole rises as far as that shortens the leg (height is then unused).  A lift in z
  // from a nearly straight leg asks the knee for a rate that grows as 1 / sqrt of the leg's
  // slack (dz = l k^2 / 4), which the rate bound turns into a swing of about 1 s.
  double knee_lift = 0.0;
  // After the settling the robot stands in the landed stance (feet apart) on the joint
  // references alone (false), or with the CoP layer back on, its frame on the landed foot
  // (true, cop_feedback.step_stance_layer).  The layer's standing law leans both legs
  // alike about their ankles, which the feet together allow and the feet apart do not (the
  // hip would be at two places); with it the robot stood after 12 of 27 shoves of 50-70 N
  // against 25 without (docs/daemon.md, "Recovery step"; docs/experiments.md, "Session 22").
  bool stance_layer = false;
};

class RecoveryStep {
 public:
  RecoveryStep(const RecoveryStepConfig& cfg, const FlexibleJointModel& lss, const FlexibleJointModel& rss);
  const RecoveryStepConfig& config() const { return cfg_; }

  // The measured CoP this close to an edge counts as on it (pinned).
  static constexpr double kPinBand = 0.005;   // m
  // The capture point xi (frame foot's frame) beyond the polygon [heel, toe] by the margin,
  // with the CoP pinned on that edge for pin_time (toe_s, heel_s: how long it has sat there).
  bool wanted(double xi, double heel, double toe, double toe_s = 1e9, double heel_s = 1e9) const {
    return wanted(xi, xi, heel, toe, toe_s, heel_s);
  }
  // The same with the capture point towards the toe (xi_toe) and towards the heel (xi_heel)
  // apart: each the largest of its edge's pin (EdgePin::peak).
  bool wanted(double xi_toe, double xi_heel, double heel, double toe, double toe_s, double heel_s) const {
    return cfg_.enabled && ((xi_toe > toe + cfg_.trigger_margin && toe_s >= cfg_.pin_time) ||
                            (xi_heel < heel - cfg_.trigger_margin && heel_s >= cfg_.pin_time));
  }
  // Plans the step from the standing posture q0 (drive order): the CoP held at the edge p the
  // capture point left by, xi and omega now.
  void plan(const Vec6& q0, double xi, double p, double omega);
  // The joint reference s_time seconds into the swing (held at its end after time).
  void reference(double s_time, JointReference& r) const;
  double length() const { return length_; }
  // The planned swing's duration (the configured time, stretched by max_rate), s.
  double time() const { return time_; }
  // The final posture: the feet length apart, the hip over their middle.
  const Vec6& landed() const { return q_end_; }
  // Touchdown in posture q_meas: plans the settling into an upright stance with the soles flat
  // at the ankles' measured distance (through the landed foot's RSS model: the stance foot
  // may be rolled, the landed one is flat) (clamped to min/max length), the hip over their middle,
  // blended from q_meas over the swing time (settle_reference); returns that distance.
  double land(const Vec6& q_meas);
  void settle_reference(double s_time, JointReference& r) const;
  // The right (swing) sole's x ahead of the left one in posture q (soles flat).
  double swing_sole_x(const Vec6& q) const;

  // (ankle, knee, hip) with the trunk upright and the sole flat, hip and sole (x, z) in the
  // stance foot's frame (trajectory.py Kinematics.leg).
  Eigen::Vector3d leg(double hip_x, double hip_z, double sole_x, double sole_z) const;

 private:
  Vec6 posture(double s) const;   // s in [0, 1]
  // The swing sole's height at s that bends the swing knee by knee_lift sin^2(pi s) beyond
  // the knee of the leg with the sole on the ground at sole_x (hip at hip_x, hip_z).
  double knee_lift_height(double hip_x, double hip_z, double sole_x, double s) const;
  // Plans length and hip path for the swing time T (the capture point at touchdown).
  void plan_for(double T, const Vec6& q0, double xi, double p, double omega);
  // The largest |dq/ds| of the planned posture over the swing, rad per unit s.
  double peak_rate_per_s() const;

  RecoveryStepConfig cfg_;
  const FlexibleJointModel *lss_, *rss_;
  std::unique_ptr<PlanarData> data_, rss_data_;
  int hip_frame_ = -1;
  double foot_ = 0.0, shank_ = 0.0, thigh_ = 0.0;   // m, heights of the frames at q = 0
  double hip0_x_ = 0.0, hip0_z_ = 0.0, hip1_x_ = 0.0, hip1_z_ = 0.0, length_ = 0.0, time_ = 0.3;
  Vec6 q_end_ = Vec6::Zero(), offset0_ = Vec6::Zero(), q_land_ = Vec6::Zero();
};

}  // namespace coman::daemon
