#include "cop_layer.hpp"

#include <algorithm>
#include <cmath>

#include <Eigen/LU>

#include "coman/core/feedforward.hpp"
#include "coman/core/planar_dynamics.hpp"

namespace coman::daemon {

CopLayer::CopLayer(const DaemonConfig& cfg, std::shared_ptr<const ComanModels> models)
    : models_(std::move(models)) {
  on_ = cop_feedback_on(cfg);
  ds_legs_ = cfg.cop_ds_legs;
  t_s_ = cfg.max_switch_delay;
  alpha_ = cfg.alpha_cop;
  balance_cop_ = cfg.cop_balance_x;
  gains_ = cfg.cop_gains;
  balance_gains_ = cfg.cop_gains;
  balance_gains_.ankle_admittance = cfg.cop_balance_admittance;
  balance_gains_.hip_accel_gain = cfg.cop_balance_hip.hip_accel_gain;   // standing: part 4
  balance_gains_.hip_return_time = cfg.cop_balance_hip.hip_return_time;
  balance_gains_.max_trunk_accel = cfg.cop_balance_hip.max_trunk_accel;
  balance_gains_.hip_edge_excess = cfg.cop_balance_hip.hip_edge_excess;
  com_offset_time_ = cfg.cop_com_offset_time;
  swing_gain_ = cfg.cop_swing_foot_gain;
  max_swing_ = cfg.cop_max_swing_foot_offset;
  split_ = cfg.cop_load_split;
  gravity_ = models_->lss.rigid.gravity;
  offsets_ = posture_offsets(models_->lss.rigid);
  lss_data_ = std::make_unique<PlanarData>(models_->lss.rigid);
  rss_data_ = std::make_unique<PlanarData>(models_->rss.rigid);
}

namespace {
// The swing sole's position and pitch from the kinematics d holds (the sole is on a body).
Eigen::Vector3d sole_after_kinematics(const FlexibleJointModel& fm, const PlanarData& d) {
  const PlanarFrame& f = fm.rigid.frames[static_cast<std::size_t>(fm.swing_sole_frame)];
  const Vec2 x = d.origin[f.body] + rotate_body(d, f.body, f.pos);
  return Eigen::Vector3d(x[0], x[1], d.phi[f.body]);
}
}  // namespace

Eigen::Vector3d CopLayer::sole_pose(bool rss, const Vec6& q) {
  const FlexibleJointModel& fm = rss ? models_->rss : models_->lss;
  PlanarData& d = rss ? *rss_data_ : *lss_data_;
  // One forward-kinematics pass for the position and the pitch.
  forward_kinematics(fm.rigid, d, to_model_coordinates(fm, q));
  kin_valid_ = false;   // d now holds this pose's kinematics, not the CoP estimate's (dcm_of)
  return sole_after_kinematics(fm, d);
}
void CopLayer::set_phase(Phase p) {
  // In double support the frame stays on the foot that carried the robot last: it is flat
  // on the ground, the one that just landed may not be yet.
  const bool before = right_frame_;
  if (p == Phase::LSS) right_frame_ = false;
  if (p == Phase::RSS) right_frame_ = true;
  frame_changed_ = frame_changed_ || right_frame_ != before;
  if (p != Phase::DS) {
    calibrating_ = false;   // the first lift-off: the CoM offset is held
    dirs_fresh_ = false;    // the next double support takes its own leg directions
  }
  phase_ = p;
}

const CopEstimate& CopLayer::estimate(const SensorFrame& s, double min_fz) {
  const FlexibleJointModel& fm = frame_model();
  PlanarData& d = frame_data();
  const VecN qm = to_model_coordinates(fm, s.q);
  cop_ = estimate_cop(fm, d, s, qm, min_fz);   // leaves d at the kinematics of qm
  kin_q_ = s.q;
  kin_right_ = right_frame_;
  kin_valid_ = fm.left_ft_frame >= 0;   // estimate_cop ran its pass
  est_valid_ = kin_valid_ && fm.swing_sole_frame >= 0;
  est_right_ = right_frame_;
  if (est_valid_) {
    est_sole_ = sole_after_kinematics(fm, d);
    est_com_ = com_position_after_kinematics(fm.rigid, d);
  }
  min_fz_ = min_fz;
  frame_changed_ = false;
  const bool frame_loaded = right_frame_ ? cop_.right_loaded : cop_.left_loaded;
  const bool other_loaded = right_frame_ ? cop_.left_loaded : cop_.right_loaded;
  heel_ = sole_.heel;
  toe_ = sole_.toe;
  if (other_loaded) {
    // The other sole from the legs' angles (its ankle is above its sole point).
    const double xo = frame_position_after_kinematics(fm.rigid, d, fm.swing_sole_frame)[0];   // estimate_cop's pass
    heel_ = frame_loaded ? std::min(heel_, xo + sole_.heel) : xo + sole_.heel;
    toe_ = frame_loaded ? std::max(toe_, xo + sole_.toe) : xo + sole_.toe;
  }
  return cop_;
}

double CopLayer::dcm_of(const Vec6& q, const Vec6& qd, bool set_omega, double& x) {
  const FlexibleJointModel& fm = frame_model();
  PlanarData& d = frame_data();
  const VecN vm = to_model_coordinates(fm, qd);
  // One kinematic pass for the CoM and its velocity; none when d holds the last estimate's
  // pass of this very posture in this frame (the measured DCM right after the estimate).
  if (kin_valid_ && kin_right_ == right_frame_ && q == kin_q_) {
    velocities_after_kinematics(fm.rigid, d, vm);
  } else {
    forward_velocities(fm.rigid, d, to_model_coordinates(fm, q), vm);
    kin_valid_ = false;   // d now holds another posture's kinematics
  }
  const Vec2 c = com_position_after_kinematics(fm.rigid, d);
  const Vec2 v = com_velocity_after_velocities(fm.rigid, d);
  if (set_omega) omega_ = std::sqrt(gravity_ / std::max(c[1], 0.1));
  x = c[0];
  return c[0] + v[0] / omega_;
}

void CopLayer::step(double p_ref, double xi_ref, double v_cop, double dt,
                    bool leak, JointReference& r) {
  const CopFeedbackGains& gains = leak ? gains_ : balance_gains_;
  dcm_ref_ = xi_ref;
  CopFeedbackInput in;
  in.cop = cop_.x;
  in.cop_valid = cop_.valid;
  in.zmp_ref = p_ref;
  in.dcm = dcm_;
  in.dcm_ref = dcm_ref_;
  in.omega = omega_;
  in.heel = heel_;
  in.toe = toe_;
  in.v_cop = v_cop;
  in.alpha_cop = alpha_;
  in.t_s = t_s_;
  in.leak = leak;
  cop_feedback_step(gains, in, dt, state_, out_);
  // The legs in contact lean: both in double support, the support leg in single support.  A
  // leg that lifts lets its lean go, one that lands takes it up, each with a first-order
  // blend (no reference step at a switch).
  const double a = std::min(1.0, dt / kLegBlendTime);
  // The rates go into the reference's velocity (so that the joint controllers' damping does
  // not resist the offsets) through a first-order filter: a rate that steps (the trunk's when
  // the polygon changes at a switch) must not step the motors' voltage.
  const double b = std::min(1.0, dt / kRateFilterTime);
  const auto blend = [&](double& v, double& rate, bool contact) {
    const double next = v + a * ((contact ? state_.lean : 0.0) - v);
    rate += b * ((next - v) / dt - rate);
    v = next;
  };
  blend(applied_.lean_left, applied_.lean_left_rate, phase_ != Phase::RSS);
  blend(applied_.lean_right, applied_.lean_right_rate, phase_ != Phase::LSS);
  applied_.trunk = state_.trunk;
  applied_.trunk_rate += b * (state_.trunk_rate - applied_.trunk_rate);
  applied_.trunk_accel += b * (state_.trunk_accel - applied_.trunk_accel);
  apply_posture_offsets(offsets_, applied_, r);
}

void CopLayer::walk(const SensorFrame& s, const TrajectorySample& smp, double v_cop, double dt,
                    JointReference& r, double plan_share_right) {
  const double sole_x = right_frame_ ? smp.right_sole_x : smp.left_sole_x;
  // The reference's DCM from its own joint motion through the same model as the
  // measurement's: a model error common to both cancels.
  if (frame_changed_) estimate(s, min_fz_);   // a switch this tick: the CoP in the new frame
  double x = 0.0, x_ref = 0.0;
  dcm_ = dcm_of(s.q, s.qdot, true, x);
  const double xi_ref = dcm_of(r.q, r.qd, false, x_ref);
  const double p_ref = smp.zmp_x - sole_x;
  // A plant whose CoM is not the model's: standing before the first lift-off the CoP sits
  // under the true CoM, so the CoP's offset from the model's CoM, less the plan's own ZMP -
  // CoM offset, is the model error b (a standing robot's CoM-offset calibration).  The same
  // joint motion then needs its CoP b further on: the ZMP reference is shifted by b for the
  // rest of the walk (shifting the measured DCM instead, so that the layer steers the true
  // CoM onto the plan, walked 9 of the 12 wrong-model runs against 10: docs/experiments.md).
  if (com_offset_time_ > 0.0 && calibrating_ && cop_.valid)
    com_offset_ += std::min(1.0, dt / com_offset_time_) * ((cop_.x - x) - (p_ref - x_ref) - com_offset_);
  step(p_ref + com_offset_, xi_ref, v_cop, dt, true, r);
  load_split(smp, plan_share_right, dt, r);
  swing_foot(s, dt, r);
}

void CopLayer::leg_length_directions(const Vec6& q) {
  // Each leg's sole from the pelvis: in the model rooted at the other foot, that leg's three
  // drives move only its own sole.  d = J^-1 (0, -1, 0): down by 1 m, x and pitch kept, as
  // damped least squares, J^T (J J^T + l^2 I)^-1 (Wampler 1986, "Manipulator inverse kinematic
  // solutions based on vector formulations and damped least-squares methods", IEEE SMC), so
  // that a straight leg (no length to give) gets a bounded direction instead of a huge one.
  const auto direction = [&](bool rss, int first, Vec6& dir) {
    const Eigen::Vector3d p0 = sole_pose(rss, q);
    Eigen::Matrix3d J;
    for (int c = 0; c < 3; ++c) {
      Vec6 qc = q;
      qc[first + c] += kLegJacobianStep;
      J.col(c) = (sole_pose(rss, qc) - p0) / kLegJacobianStep;
    }
    const Eigen::Matrix3d JJt = J * J.transpose() + kLegDamping * kLegDamping * Eigen::Matrix3d::Identity();
    const Eigen::Vector3d u = J.transpose() * JJt.partialPivLu().solve(Eigen::Vector3d(0.0, -1.0, 0.0));
    dir.setZero();
    for (int c = 0; c < 3; ++c) dir[first + c] = u[c];
  };
  direction(true, 0, dir_left_);     // rooted at the right foot: the left leg, drives 0..2
  direction(false, 3, dir_right_);   // rooted at the left foot: the right leg, drives 3..5
}

void CopLayer::load_split(const TrajectorySample& smp, double plan_share_right, double dt, JointReference& r) {
  // At the end of a double support the foot that lifts next still carries about half the
  // weight under the DS law's equal torque split (docs/daemon.md, "Walking"): the foot-force
  // difference control (load_split.hpp) moves the load to the planned split by lengthening
  // one leg and shortening the other.  In single support both legs' lengthenings let go over
  // kSplitRelease: the lifted leg's at once would put the foot back on the ground (the plan
  // lifts it slowly), the support leg's over the 50 ms leg blend stepped the motors' voltage
  // by 0.6 V per tick after the lift-off (the joints then follow the offset).
  if (!(split_.gain > 0.0)) return;
  if (phase_ == Phase::DS) {
    if (!dirs_fresh_) {
      leg_length_directions(r.q);
      dirs_fresh_ = true;
    }
    const double share = planned_right_share(smp.zmp_x, smp.left_sole_x, smp.right_sole_x, plan_share_right,
                                             split_.min_spread);
    const double dz = lengthen_right_ - lengthen_left_;
    const double rate = load_split_rate(split_, share, cop_.fz_left, cop_.fz_right, dz);
    const double mean = 0.5 * (lengthen_left_ + lengthen_right_) * (1.0 - std::min(1.0, dt / kLegBlendTime));
    const double next = std::clamp(dz + dt * rate, -split_.max_offset, split_.max_offset);
    lengthen_right_ = mean + 0.5 * next;
    lengthen_left_ = mean - 0.5 * next;
  } else {
    const double support = std::min(1.0, dt / kSupportRelease), lifted = std::min(1.0, dt / kSplitRelease);
    lengthen_left_ -= (phase_ == Phase::LSS ? support : lifted) * lengthen_left_;
    lengthen_right_ -= (phase_ == Phase::RSS ? support : lifted) * lengthen_right_;
  }
  split_offsets_ = lengthen_left_ * dir_left_ + lengthen_right_ * dir_right_;
  r.q += split_offsets_;
}

void CopLayer::swing_foot(const SensorFrame& s, double dt, JointReference& r) {
  // A plant whose masses and CoMs are not the model's takes gravity torques the feed-forward
  // does not give: the support leg's joints settle off their references and pitch the trunk
  // and, through the swing leg, the swing foot (with the CoMs 10 mm ahead its toe drops ~3 mm
  // and strikes the ground 0.1-0.2 s before the planned touchdown, docs/experiments.md).
  // Integral action on the swing sole's pitch error, in the support foot's model from the
  // measured against the reference angles, through the swing ankle's reference (the PI
  // regulation of an inexact gravity model, Kelly, Santibanez and Loria 2005, "Control of
  // robot manipulators in joint space", ch. 9, here on the task coordinate the touchdown
  // needs: the swing-foot attitude).  In double support the offsets let go over the leg
  // blend time (the sole lies on the ground).
  if (swing_gain_ <= 0.0) return;
  const double a = std::min(1.0, dt / kLegBlendTime);
  const int swing = phase_ == Phase::LSS ? 3 : phase_ == Phase::RSS ? 0 : -1;   // its first drive
  for (int i = 0; i < 6; ++i)
    if (swing < 0 || i < swing || i >= swing + 3) swing_foot_[i] -= a * swing_foot_[i];
  if (swing >= 0) {
    // e = pose(q) - pose(q_r); o' = -k J^-1 e with J = d pose / d q_swing at q_r, from the
    // kinematics of q_r (frame_jacobian_after_kinematics) through the drives' map to the
    // model's joints: d q_m / d q = (S^T S)^-1 S^T (to_model_coordinates).
    const Eigen::Vector3d p_r = swing_sole_pose(r.q);
    const FlexibleJointModel& fm = frame_model();
    const FrameJacobian Jm = frame_jacobian_after_kinematics(fm.rigid, frame_data(), fm.swing_sole_frame);
    Eigen::Matrix3d J = Eigen::Matrix3d::Zero();
    for (int c = 0; c < 3; ++c)
      for (int j = 0; j < fm.nq(); ++j)
        if (fm.S(swing + c, j) != 0.0) J.col(c) += Jm.col(j) * (fm.S(swing + c, j) / fm.joint_drives[static_cast<std::size_t>(j)]);
    const Eigen::Vector3d e = measured_swing_sole_pose(s.q) - p_r;   // the estimate's pass
    const Eigen::Vector3d rate = -swing_gain_ * J.partialPivLu().solve(e);
    // A straight swing leg (hip, knee and ankle in line) makes J singular: no rate is
    // defined there, the offsets are held (the differences' truncation error had hidden it
    // behind huge finite rates that drove the offsets to their clamp).
    if (rate.allFinite())
      for (int c = 0; c < 3; ++c)
        swing_foot_[swing + c] = std::clamp(swing_foot_[swing + c] + dt * rate[c], -max_swing_, max_swing_);
  }
  r.q += swing_foot_;
}

void CopLayer::balance(const SensorFrame& s, double v_cop, double dt, JointReference& r) {
  // Standing: CoP and CoM at rest over the desired CoP; the lean holds what it takes.
  double x = 0.0;
  dcm_ = dcm_of(s.q, s.qdot, true, x);
  step(balance_cop_ + balance_shift_, balance_cop_ + balance_shift_, v_cop, dt, false, r);
}

}  // namespace coman::daemon
