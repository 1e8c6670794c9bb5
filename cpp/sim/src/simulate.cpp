#include "coman/sim/simulate.hpp"

#include <cmath>
#include <limits>

namespace coman::sim {

VoltageTable::VoltageTable(Table rows) : rows_(std::move(rows)) {
  if (rows_.rows() < 1) throw OptionsError("VoltageTable: needs at least one row of 6 voltages");
  if (!rows_.allFinite()) throw OptionsError("VoltageTable: voltages must be finite");
}

void VoltageTable::compute(const SensorFrame&, double, Vec6& volts) {
  volts = rows_.row(std::min<Eigen::Index>(k_, rows_.rows() - 1)).transpose();
  ++k_;
}

BaselineMotorPd::BaselineMotorPd(std::shared_ptr<const ComanModels> models, Phase gravity_model,
                                 const Vec6& kp, const Vec6& kd)
    : models_(std::move(models)), phase_(gravity_model), kp_(kp), kd_(kd) {
  if (!models_) throw OptionsError("BaselineMotorPd: models must not be null");
  if (!kp_.allFinite() || !kd_.allFinite() || (kp_.array() < 0.0).any() || (kd_.array() < 0.0).any())
    throw OptionsError("BaselineMotorPd: gains must be finite and >= 0");
  clear_setpoints();
}

void BaselineMotorPd::clear_setpoints() {
  n_ = 1;   // the zero set-point from the start, replaced by add_setpoint(-inf, q)
  add_setpoint(-std::numeric_limits<double>::infinity(), Vec6::Zero());
}

void BaselineMotorPd::add_setpoint(double t, const Vec6& q_d) {
  if (!q_d.allFinite()) throw OptionsError("BaselineMotorPd: set-point must be finite");
  if (std::isnan(t)) throw OptionsError("BaselineMotorPd: set-point time must not be NaN");
  if (t != -std::numeric_limits<double>::infinity() && !(t >= sp_[n_ - 1].t))
    throw OptionsError("BaselineMotorPd: set-points must be added in time order");
  if (t != -std::numeric_limits<double>::infinity() && n_ >= kMaxSetpoints)
    throw OptionsError("BaselineMotorPd: at most 8 set-points (clear_setpoints first)");
  const FlexibleJointModel& fm = models_->model(phase_);
  Sp s;
  s.t = t;
  s.theta_ref = static_motor_positions_of_drives(fm, q_d);
  s.v_ff = fm.P.cwiseProduct(s.theta_ref - q_d).cwiseQuotient(fm.KVT);
  if (t == -std::numeric_limits<double>::infinity()) {   // replaces the set-point from the start
    sp_[0] = s;
    n_ = std::max(n_, 1);
    return;
  }
  sp_[n_++] = s;
}

void BaselineMotorPd::compute(const SensorFrame& s, double t, Vec6& volts) {
  int k = 0;
  while (k + 1 < n_ && t >= sp_[k + 1].t) ++k;
  const Sp& p = sp_[k];
  volts = p.v_ff + kp_.cwiseProduct(p.theta_ref - s.theta) - kd_.cwiseProduct(s.theta_dot);
}

void SimulationLog::resize(Eigen::Index n) {
  rows = n;
  t.setConstant(n, std::numeric_limits<double>::quiet_NaN());
  for (Mat* m : {&q, &qdot, &theta, &theta_dot, &tau, &ft_left, &ft_right, &volts})
    m->setConstant(n, 6, std::numeric_limits<double>::quiet_NaN());
  com.setZero(n, 2);
  com_vel.setZero(n, 2);
  upper_body.setZero(n, 3);
  cop_x.setConstant(n, std::numeric_limits<double>::quiet_NaN());
  energy.setConstant(n, std::numeric_limits<double>::quiet_NaN());
  contact_left.setZero(n);
  contact_right.setZero(n);
  phase.setZero(n);
  fallen.setZero(n);
}

void SimulationLog::record(Eigen::Index k, const Plant& plant, double e) {
  const SensorFrame& s = plant.sensors();
  const PlantTruth& tr = plant.truth();
  t[k] = tr.time;
  q.row(k) = s.q.transpose();
  qdot.row(k) = s.qdot.transpose();
  theta.row(k) = s.theta.transpose();
  theta_dot.row(k) = s.theta_dot.transpose();
  tau.row(k) = s.tau.transpose();
  ft_left.row(k) = s.ft_left.transpose();
  ft_right.row(k) = s.ft_right.transpose();
  com.row(k) = tr.com.transpose();
  com_vel.row(k) = tr.com_vel.transpose();
  upper_body(k, 0) = tr.upper_body_pos[0];
  upper_body(k, 1) = tr.upper_body_pos[1];
  upper_body(k, 2) = tr.upper_body_pitch;
  cop_x[k] = tr.cop_x;
  energy[k] = e;
  contact_left[k] = tr.left.contact;
  contact_right[k] = tr.right.contact;
  phase[k] = static_cast<int>(tr.phase);
  fallen[k] = tr.fallen;
  fall_reason = static_cast<int>(tr.fall_reason);
}

SimulationLog simulate(Plant& plant, VoltagePolicy& policy, double duration,
                       const SimulateOptions& o) {
  if (!std::isfinite(duration) || duration < 0.0)
    throw OptionsError("simulate: duration must be finite and >= 0");
  const auto ticks = static_cast<Eigen::Index>(std::llround(duration / plant.io_period()));
  SimulationLog log;
  log.resize(ticks + 1);
  const double nan = std::numeric_limits<double>::quiet_NaN();
  log.record(0, plant, o.record_energy ? plant.energy() : nan);
  policy.start(plant.sensors(), plant.time());
  Vec6 V;
  Eigen::Index k = 0;
  for (; k < ticks; ++k) {
    if (o.stop_on_fall && plant.fallen()) break;
    policy.compute(plant.sensors(), plant.time(), V);
    log.volts.row(k) = V.transpose();
    plant.step(V);
    log.record(k + 1, plant, o.record_energy ? plant.energy() : nan);
  }
  if (k < ticks) {   // stopped early: keep rows 0..k
    const Eigen::Index n = k + 1;
    SimulationLog out;
    out.resize(n);
    out.t = log.t.head(n);
    for (auto [dst, src] : {std::pair{&out.q, &log.q}, {&out.qdot, &log.qdot},
                            {&out.theta, &log.theta}, {&out.theta_dot, &log.theta_dot},
                            {&out.tau, &log.tau}, {&out.ft_left, &log.ft_left},
                            {&out.ft_right, &log.ft_right}, {&out.volts, &log.volts},
                            {&out.com, &log.com}, {&out.com_vel, &log.com_vel},
                            {&out.upper_body, &log.upper_body}})
      *dst = src->topRows(n);
    out.cop_x = log.cop_x.head(n);
    out.energy = log.energy.head(n);
    out.contact_left = log.contact_left.head(n);
    out.contact_right = log.contact_right.head(n);
    out.phase = log.phase.head(n);
    out.fallen = log.fallen.head(n);
    out.fall_reason = log.fall_reason;
    return out;
  }
  return log;
}

}  // namespace coman::sim
