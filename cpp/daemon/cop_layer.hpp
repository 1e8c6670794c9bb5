// The daemon's CoP / ZMP feedback layer (docs/daemon.md, "CoP feedback"): the state and the
// measurements of coman/core/cop_feedback.hpp, on top of the joint controllers.  It forms
// everything in the frame of one foot on the ground (the "frame foot": the support foot in
// single support, the last support foot in double support, the left foot when standing),
// with the single-support model rooted there and both legs' measured angles, so that with
// the feet apart each FT sensor and each sole sits where its foot is (the lumped DS model
// puts both at one foot).  Nothing here allocates after construction.
#pragma once

#include <memory>

#include "coman/core/coman_models.hpp"
#include "coman/core/cop.hpp"
#include "coman/core/cop_feedback.hpp"
#include "coman/core/load_split.hpp"
#include "coman/core/sensor_frame.hpp"
#include "daemon_config.hpp"
#include "trajectory_file.hpp"

namespace coman::daemon {

class CopLayer {
 public:
  CopLayer(const DaemonConfig& cfg, std::shared_ptr<const ComanModels> models);
  bool on() const { return on_; }
  bool ds_legs() const { return on_ && ds_legs_; }

  // The phase the loop is in now (the frame foot follows it).
  void set_phase(Phase p);
  bool right_frame() const { return right_frame_; }

  // The CoP of the loaded feet and the support polygon of the loaded soles, in the frame
  // foot's frame (origin on the ground under its ankle).  min_fz: a foot carrying less is
  // unloaded.
  const CopEstimate& estimate(const SensorFrame& s, double min_fz);
  double heel() const { return heel_; }
  double toe() const { return toe_; }
  // The CoM of the last estimate's posture q in the model rooted at the right foot (rss) or
  // the left, from its kinematic pass (com_position to the bit); false when the last
  // estimate was of another posture or frame, or made no pass.
  bool estimated_com(bool rss, const Vec6& q, Vec2& com) const {
    if (!est_valid_ || est_right_ != rss || !(q == kin_q_)) return false;
    com = est_com_;
    return true;
  }

  // Walking: track the trajectory's ZMP (sample `smp`, frame foot's sole at sole_x in the
  // world).  Balance: the desired CoP `cfg.cop_feedback.balance_cop_x` under the ankles.
  // v_cop: the CoP speed bound of eq. (25).  r is modified in place.  plan_share_right: the
  // loop's planned right share of the load, the load split's target where the ankles are too
  // close for the ZMP to give one (load_split.hpp).
  void walk(const SensorFrame& s, const TrajectorySample& smp, double v_cop, double dt, JointReference& r,
            double plan_share_right = 0.5);
  void balance(const SensorFrame& s, double v_cop, double dt, JointReference& r);
  // r with the offsets as applied now (no update): what the controllers see this tick,
  // for the bumpless transfer at a switch.
  void apply_current(JointReference& r) const {
    apply_posture_offsets(offsets_, applied_, r);
    r.q += swing_foot_ + split_offsets_;
  }
  // Hold and every mode change: offsets back to zero (hold takes the measured posture).
  void reset() {
    state_.reset();
    applied_ = PostureOffsetValues{};
    com_offset_ = 0.0;
    calibrating_ = true;
    balance_shift_ = 0.0;
    swing_foot_.setZero();
    lengthen_left_ = lengthen_right_ = 0.0;
    split_offsets_.setZero();
  }

  const CopFeedbackState& state() const { return state_; }
  const PostureOffsetValues& applied() const { return applied_; }
  const CopFeedbackOutput& output() const { return out_; }
  double dcm_error() const { return dcm_ - dcm_ref_; }
  // The measured capture point (DCM) x + xdot / omega of the last tick, frame foot's frame, and omega.
  double dcm() const { return dcm_; }
  double omega() const { return omega_; }
  // Balance: the desired CoP and DCM this far ahead of balance_cop_x (after a recovery step:
  // the middle of the new stance); reset() clears it.
  void set_balance_target(double dx) { balance_shift_ = dx; }
  // The CoM offset of the plant from the model, m (walking; see walk()).
  double com_offset() const { return com_offset_; }
  // The swing-foot offsets on the swing leg's references, drive order (walking; see
  // swing_foot()), rad.
  const Vec6& swing_foot_offsets() const { return swing_foot_; }
  // The load split's leg lengthenings (right minus left: dz of load_split.hpp), m, and its
  // offsets on the references, drive order, rad.
  double load_split_dz() const { return lengthen_right_ - lengthen_left_; }
  const Vec6& load_split_offsets() const { return split_offsets_; }

 private:
  const FlexibleJointModel& frame_model() const { return right_frame_ ? models_->rss : models_->lss; }
  PlanarData& frame_data() { return right_frame_ ? *rss_data_ : *lss_data_; }
  // xi = x + xdot / omega of q, qd in the frame foot's frame; sets omega_ from the height;
  // x: the CoM's x.
  double dcm_of(const Vec6& q, const Vec6& qd, bool set_omega, double& x);
  // leak: walking (the offsets return to the plan, the walking gains); else standing.
  void step(double p_ref, double xi_ref, double v_cop, double dt, bool leak, JointReference& r);
  // Walking, single support: the swing sole's pose (measured against the reference r, both
  // in the support foot's model) through the swing leg's references; r.q += the offsets.
  void swing_foot(const SensorFrame& s, double dt, JointReference& r);
  // The swing sole's x, z, pitch in the frame foot's model, q in drive order.
  Eigen::Vector3d swing_sole_pose(const Vec6& q) { return sole_pose(right_frame_, q); }
  // The same for the measured posture s.q: the estimate's pass when it was of s.q in this frame.
  Eigen::Vector3d measured_swing_sole_pose(const Vec6& q) {
    if (est_valid_ && est_right_ == right_frame_ && q == kin_q_) return est_sole_;
    return swing_sole_pose(q);
  }
  // The same in the model rooted at the right foot (rss: the left sole) or the left (the right sole).
  Eigen::Vector3d sole_pose(bool rss, const Vec6& q);
  // Walking, double support: the foot-force difference control (load_split.hpp) through the
  // legs' lengths; r.q += the offsets.
  void load_split(const TrajectorySample& smp, double plan_share_right, double dt, JointReference& r);
  // Each leg's drive offsets per m of lengthening (its sole down from the pelvis, its x and
  // pitch kept) at posture q, by differences.
  void leg_length_directions(const Vec6& q);

  std::shared_ptr<const ComanModels> models_;
  bool on_ = false, ds_legs_ = true;
  double t_s_ = 0.05, alpha_ = 0.5, balance_cop_ = 0.0, balance_shift_ = 0.0, gravity_ = 9.81;
  CopFeedbackGains gains_, balance_gains_;   // walking, standing (a stiffer ankle admittance)
  PostureOffsets offsets_;
  std::unique_ptr<PlanarData> lss_data_, rss_data_;
  Phase phase_ = Phase::DS;
  bool right_frame_ = false;
  bool frame_changed_ = false;   // the frame foot changed since the last estimate
  // The frame data holds the kinematics of posture kin_q_ in frame kin_right_ (estimate's
  // pass), which dcm_of reuses for the same posture.
  bool kin_valid_ = false, kin_right_ = false;
  // What the last estimate's pass gave (posture kin_q_ in frame est_right_), kept past later
  // passes on the frame data: the frame model's swing-sole pose and CoM.
  bool est_valid_ = false, est_right_ = false;
  Eigen::Vector3d est_sole_ = Eigen::Vector3d::Zero();
  Vec2 est_com_ = Vec2::Zero();
  Vec6 kin_q_ = Vec6::Zero();
  double min_fz_ = 10.0;
  CopEstimate cop_;
  double heel_ = kSoleHeelX, toe_ = kSoleToeX, omega_ = 5.4, dcm_ = 0.0, dcm_ref_ = 0.0;
  SupportPolygon sole_;
  CopFeedbackState state_;
  PostureOffsetValues applied_;
  static constexpr double kLegBlendTime = 0.05;     // s, a leg's lean in and out at a switch
  static constexpr double kRateFilterTime = 0.005;  // s, the offsets' rates into qd
  CopFeedbackOutput out_;
  // The plant's CoM against the model's, from the CoP standing (walking, before the first
  // lift-off), then held: com_offset_time_ 0 turns it off.
  double com_offset_time_ = 0.0, com_offset_ = 0.0;
  bool calibrating_ = true;
  // The swing foot's pose (cop_feedback.swing_foot_gain): offsets on the swing leg's drives.
  double swing_gain_ = 0.0, max_swing_ = 0.1;
  Vec6 swing_foot_ = Vec6::Zero();
  // The load split (cop_feedback.load_split_gain): each leg's lengthening, m, its drive
  // offsets per m (computed on entering each double support) and the offsets they give.
  LoadSplitGains split_;
  double lengthen_left_ = 0.0, lengthen_right_ = 0.0;
  Vec6 dir_left_ = Vec6::Zero(), dir_right_ = Vec6::Zero(), split_offsets_ = Vec6::Zero();
  bool dirs_fresh_ = false;   // dir_* are this double support's
  static constexpr double kSplitRelease = 0.2;     // s, single support: the lifted leg's lengthening lets go
  static constexpr double kSupportRelease = 0.1;   // s, ... and the support leg's
  static constexpr double kLegDamping = 0.005;   // m/rad, the damped least squares of the leg directions
  static constexpr double kLegJacobianStep = 1e-5;   // rad, the legs' sole Jacobians by differences (once per DS)
};

}  // namespace coman::daemon
