#include "control_loop.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>

#include "coman/core/ds_legs.hpp"
#include "coman/core/ds_whole_body.hpp"
#include "coman/core/errors.hpp"
#include "coman/core/planar_dynamics.hpp"
#include "loop_constants.hpp"

namespace coman::daemon {

const char* mode_name(Mode m) {
  switch (m) {
    case Mode::Idle: return "idle";
    case Mode::Hold: return "hold";
    case Mode::Balance: return "balance";
    case Mode::Walk: return "walk";
    case Mode::Safe: return "safe";
    case Mode::Estop: return "estop";
    case Mode::Damp: return "damp";
  }
  return "?";
}

Vec6 SafetyChain::apply(const Vec6& desired, const SensorFrame& s, const Vec6& prev,
                        std::uint8_t& saturated, std::uint8_t& slewed, bool& soft) const {
  Vec6 v = desired;
  soft = false;
  for (int i = 0; i < kNumDrives; ++i) {
    if (!std::isfinite(v[i])) v[i] = 0.0;
    // Joint-limit soft stop: a spring pushing back from `margin` inside each limit.
    const double q = s.q[i];
    if (std::isfinite(q)) {
      if (q > upper[i] - margin) {
        v[i] -= gain * (q - (upper[i] - margin));
        soft = true;
      } else if (q < lower[i] + margin) {
        v[i] += gain * ((lower[i] + margin) - q);
        soft = true;
      }
    }
  }
  saturated = 0;
  slewed = 0;
  for (int i = 0; i < kNumDrives; ++i) {
    if (v[i] > voltage || v[i] < -voltage) {
      v[i] = std::clamp(v[i], -voltage, voltage);
      saturated |= static_cast<std::uint8_t>(1u << i);
    }
    const double dv = v[i] - prev[i];
    if (dv > slew || dv < -slew) {
      v[i] = prev[i] + std::clamp(dv, -slew, slew);
      slewed |= static_cast<std::uint8_t>(1u << i);
    }
    v[i] = std::clamp(v[i], -voltage, voltage);
  }
  return v;
}

Vec6 SafetyChain::ramp_to_zero(const Vec6& prev, std::uint8_t& slewed) const {
  Vec6 v;
  slewed = 0;
  for (int i = 0; i < kNumDrives; ++i) {
    const double p = std::isfinite(prev[i]) ? std::clamp(prev[i], -voltage, voltage) : 0.0;
    v[i] = p - std::clamp(p, -slew, slew);   // toward 0, never past it
    if (v[i] != 0.0) slewed |= static_cast<std::uint8_t>(1u << i);
  }
  return v;
}

Vec6 SafetyChain::safe_output(const Vec6& theta_dot, double damping, std::uint8_t& saturated) const {
  Vec6 v;
  saturated = 0;
  for (int i = 0; i < kNumDrives; ++i) {
    v[i] = std::isfinite(theta_dot[i]) ? -damping * theta_dot[i] : 0.0;
    if (v[i] > voltage || v[i] < -voltage) {
      v[i] = std::clamp(v[i], -voltage, voltage);
      saturated |= static_cast<std::uint8_t>(1u << i);
    }
  }
  return v;
}

ControlLoop::ControlLoop(const DaemonConfig& cfg, std::shared_ptr<const ComanModels> models,
                         const GainSet& gains, hal::Hal& hal, Queues& queues)
    : cfg_(cfg), models_(std::move(models)), hal_(hal), q_(queues), cop_layer_(cfg, models_),
      step_(cfg.recovery_step, models_->lss, models_->rss) {
  ControllerParams params;
  params.saturation = Saturation{Vec6::Constant(cfg.voltage)};
  params.feedforward = feedforward_terms(cfg);   // config: feedforward
  tracking_ = params.feedforward == kFfExact;
  rates_ = (params.feedforward & kFfRates) != 0;
  slot_of_code_.fill(-1);
  for (const ControllerInfo* ci : registered_controllers()) {
    const ControllerGains* cg = gains.find(ci->name);
    if (!cg) continue;
    slot_of_code_[static_cast<std::size_t>(ci->code)] = static_cast<std::int8_t>(slot_info_.size());
    slot_info_.push_back(ci);
    for (Phase p : {Phase::DS, Phase::LSS, Phase::RSS}) {
      params.gains = cg->phase[static_cast<int>(p)];
      controllers_[static_cast<int>(p)].push_back(make_controller(*ci, models_->model(p), params));
    }
  }
  const ControllerInfo& chosen = controller_or_throw(cfg.controller.name(), cfg.source + ": controller");
  if (slot_of_code_[static_cast<std::size_t>(chosen.code)] < 0)
    throw ConfigError(gains.source + ": no gains for controller " + chosen.name + " (controller: " + chosen.name + ")");
  active_ = slot_of_code_[static_cast<std::size_t>(chosen.code)];
  phase_ = cfg.initial_phase;
  // Joint limits in drive order: the LSS model's order is the drive order.
  safety_.lower = models_->lss.rigid.lower;
  safety_.upper = models_->lss.rigid.upper;
  safety_.margin = cfg.soft_stop_margin;
  safety_.gain = cfg.soft_stop_gain;
  safety_.voltage = cfg.voltage;
  safety_.slew = cfg.slew_v_per_tick;
  status_every_ = std::max<std::int64_t>(1, std::llround(cfg.rate_hz / cfg.status_rate_hz));
  dt_ = 1.0 / cfg.rate_hz;
  period_us_ = 1e6 / cfg.rate_hz;
  bump_decay_ = std::exp(-1.0 / (bumpless_time_constant(cfg) * cfg.rate_hz));
  cop_speed_alpha_ = std::min(1.0, dt_ / loop_constants::kCopSpeedFilterTime);
  cop_speed_decay_ = std::exp(-dt_ / loop_constants::kCopSpeedBoundDecayTime);
  switch_on_schedule_ = !switch_on_forces(cfg);
  cop_layer_.set_phase(phase_);
  for (Phase p : {Phase::DS, Phase::LSS, Phase::RSS})
    data_[static_cast<int>(p)] = std::make_unique<PlanarData>(models_->model(p).rigid);
  condition_.alpha_cop = cfg.alpha_cop;
  weight_ = models_->lss.rigid.total_mass * models_->lss.rigid.gravity;
  ds_per_leg_ = daemon::ds_per_leg(cfg);
  ds_whole_body_ = cfg.ds_feedforward == DsFeedforward::WholeBody;
  blend_.width = cfg.gain_blend;
  // Size the whole-body references' link vectors now (the real-time path must not allocate).
  motor_reference(models_->lss, JointReference{}, kFfGravityOnly, wb_ref_);
  motor_reference(models_->rss, JointReference{}, kFfGravityOnly, wb_scratch_);
}

double ControlLoop::ds_right_share() const {
  if (phase_ == Phase::LSS) return 0.0;   // in single support the support foot carries it
  if (phase_ == Phase::RSS) return 1.0;
  return coman::ds_right_share(share_from_, share_to_, share_t0_, share_t1_, now_s_);
}

GainBlendWeights ControlLoop::gain_blend_weights_now() const {
  if (phase_ != Phase::DS) return {};
  return gain_blend_weights(blend_, now_s_);
}

PhaseGains ControlLoop::ds_gains(int slot) const {
  const auto gains_of = [&](Phase p) -> const PhaseGains& { return controllers_[static_cast<int>(p)][slot]->gains(); };
  if (!(blend_.width > 0.0)) return gains_of(Phase::DS);
  // Out of DS: the double support a switch would enter now starts on this phase's gains.
  if (phase_ != Phase::DS) return gains_of(phase_);
  const GainBlendWeights w = gain_blend_weights(blend_, now_s_);
  return blend_gains(gains_of(Phase::DS), gains_of(blend_.has_prev ? blend_.prev : Phase::DS),
                     gains_of(blend_.has_next ? blend_.next : Phase::DS), w);
}

void ControlLoop::plan_ds_share(std::size_t next) {
  share_t0_ = now_s_;
  share_to_ = 0.5;
  share_t1_ = now_s_ + loop_constants::kDsShareSettleTime;
  blend_.has_next = false;
  if (!traj_) return;
  const auto& sws = traj_->switches();
  for (std::size_t i = next; i < sws.size(); ++i)
    if (sws[i].from == Phase::DS) {
      share_to_ = sws[i].to == Phase::RSS ? 1.0 : 0.0;
      share_t1_ = std::max(now_s_, 1e-6 * static_cast<double>(walk_t0_us_) + sws[i].t_d - cfg_.early_window);
      // The gain blend reaches the next support's gains when the load share reaches its foot.
      blend_.has_next = true;
      blend_.next = sws[i].to;
      blend_.t_end = share_t1_;
      return;
    }
}

void ControlLoop::estimate_cop() {
  // The CoP uses the phase model: in double support both sensors at the DS model's common
  // foot, as the paper's DS model (feet together) assumes and the reduced plant reports.
  const FlexibleJointModel& fm = models_->model(phase_);
  if (!frame_finite_) {
    cop_.valid = false;   // no estimate from a bad frame (the records must not show a stale one)
    return;
  }
  // With the CoP layer the frame foot's single-support model places each sensor and sole
  // where its foot is (cop_layer.hpp); its speed is taken in the world (the frame changes
  // feet at a switch).
  const bool layer = cop_layer_.on();
  const double min_load = loop_constants::kMinCopLoadFraction * weight_;
  cop_ = layer ? cop_layer_.estimate(frame_, min_load)
               : coman::estimate_cop(fm, *data_[static_cast<int>(phase_)], frame_,
                                     to_model_coordinates(fm, frame_.q), min_load);
  if (!cop_.valid) return;
  // CoP speed: first-order filtered derivative (20 ms), bound = decaying max over ~0.5 s.
  const double x = layer ? support_sole_x_ + cop_.x : cop_.x;
  if (std::isfinite(cop_prev_)) {
    const double v = (x - cop_prev_) / dt_;
    v_cop_ += (v - v_cop_) * cop_speed_alpha_;
  }
  cop_prev_ = x;
  v_cop_max_ = std::max(std::abs(v_cop_), v_cop_max_ * cop_speed_decay_);
  // eq. (24): distance to the polygon edge.  In single support the support foot (model
  // origin at its sole); in double support the feet as the model has them (together), or
  // with the CoP layer the hull of the loaded soles where they are.
  eps_ = layer ? SwitchingCondition::edge_distance(cop_.x, cop_layer_.heel(), cop_layer_.toe())
              : SwitchingCondition::edge_distance(cop_.x, foot_.heel, foot_.toe);
  margin_ = condition_.margin(eps_, v_cop_max_, cfg_.max_switch_delay);
}

double ControlLoop::transfer(Phase to, int slot, const JointReference& r) {
  // The voltage jump a switch causes: both controllers on the same frame and reference (the
  // reference as the CoP layer modifies it, so that its offsets meet both controllers).
  JointReference rm = r;
  if (cop_layer_.on()) cop_layer_.apply_current(rm);
  const Phase from = phase_;
  const int from_slot = active_;
  LawShift legs_from, legs_to, wb_from, wb_to;
  const Vec6 before = volts_of(from, from_slot, rm, from_out_, legs_from, wb_from, from_gains_);
  if (to != phase_) {
    if (to == Phase::DS) {   // the load starts on the foot it was on (switch_phase plans its move)
      share_from_ = share_to_ = from == Phase::RSS ? 1.0 : 0.0;
      share_t0_ = share_t1_ = now_s_;
      // ... and the gains on the phase's it leaves (gain_blend.hpp).
      blend_.has_prev = true;
      blend_.prev = from;
      blend_.t_in = now_s_;
      blend_.has_next = false;
    }
    phase_ = to;
    hal_.on_phase(to);
    cop_layer_.set_phase(to);
  }
  active_ = slot;
  // Bumpless transfer: the new controller starts from the old one's output (a controller
  // with state from its activate, the rest through the offset, which decays with the
  // walk.bumpless_time_constant, docs/daemon.md).
  active().activate(before + bump_);
  const Vec6 after = volts_of(phase_, active_, rm, to_out_, legs_to, wb_to, to_gains_);
  terms_ = decompose_switch_jump({&models_->model(from), &from_gains_, &from_out_, legs_from, wb_from},
                                 {&models_->model(phase_), &to_gains_, &to_out_, legs_to, wb_to}, frame_, rm, rates_);
  // Off (walk.bumpless_transfer): the raw jump reaches the motors.
  if (cfg_.bumpless_transfer) bump_ += before - after;
  return (after - before).cwiseAbs().maxCoeff();
}

double ControlLoop::candidate_jump(Phase to, const JointReference& r) {
  JointReference rm = r;
  if (cop_layer_.on()) cop_layer_.apply_current(rm);
  LawShift legs_from, legs_to, wb_from, wb_to;
  const Vec6 before = volts_of(phase_, active_, rm, from_out_, legs_from, wb_from, from_gains_);
  const Vec6 after = volts_of(to, active_, rm, to_out_, legs_to, wb_to, to_gains_);
  return (after - before).cwiseAbs().maxCoeff();
}

void ControlLoop::switch_phase(Phase to, double t, double t_d, const JointReference& r,
                               bool scheduled) {
  const Phase from = phase_;
  last_jump_ = transfer(to, active_, r);
  if (to == Phase::DS && from != Phase::DS)   // the load's move: to the next switch's support foot
    plan_ds_share(scheduled ? pending_switch_ + 1 : static_cast<std::size_t>(-1));
  jump_this_tick_ = last_jump_;
  max_jump_ = std::max(max_jump_, last_jump_);
  ++switch_count_;
  if (!scheduled) return;
  // eq. (26)-(27) with the actual switching-time error; the fault latches like the others.
  const double t_s = std::abs(t - t_d);
  // This tick's record carries the margin of eq. (27) with the actual t_s (every other tick:
  // the bound max_switch_delay), so the log holds each switch's verdict and margin.
  margin_ = condition_.margin(eps_, v_cop_max_, t_s);
  if (margin_ < 0.0) {
    ++violations_;
    faults_ |= kFaultSwitchCondition;
  }
}

JointReference ControlLoop::balance_reference(std::int64_t now_us) {
  // The recovery step (recovery_step.hpp): the capture point of the CoP layer's last tick.
  if (stepping_) {
    const double t = 1e-6 * static_cast<double>(now_us - step_t0_us_);
    JointReference r;
    step_.reference(t, r);
    // Touchdown as the walk's SS -> DS switch: the swing foot loaded (walk.load_fraction),
    // after half the swing; forced max_switch_delay after its end.
    const double T = step_.time();
    if ((t >= 0.5 * T && cop_.fz_right > cfg_.load_fraction * weight_) || t > T + cfg_.max_switch_delay) {
      // Standing on where the feet landed: from the measured posture (an early touchdown,
      // the body tipped, lands short of the plan) into an upright stance there, the CoP
      // target between the ankles.
      stepping_ = false;
      settling_ = true;
      step_t0_us_ = now_us;
      const double length = step_.land(frame_.all_finite() ? frame_.q : r.q);
      step_.settle_reference(0.0, r);
      switch_phase(Phase::DS, 0.0, 0.0, r, false);
      // The CoP layer's frame on the landed foot (flat; the stance foot may be rolled or lift):
      // the middle of the stance is half the step behind its ankle.
      cop_layer_.set_phase(Phase::RSS);
      cop_layer_.set_phase(Phase::DS);
      balance_shift_ = -0.5 * length;
    }
    return r;
  }
  if (settling_) {
    const double t = 1e-6 * static_cast<double>(now_us - step_t0_us_);
    JointReference r;
    step_.settle_reference(t, r);
    if (t >= step_.time()) {
      // The landed stance: on the joint references alone (the layer and the trigger stay
      // off, also after balance is entered again, until a new balance set-point), or with
      // the layer back (step_stance_layer), its target half the step behind the landed ankle.
      settling_ = false;
      landed_stance_ = true;
      balance_q_ = step_.landed();
      cop_layer_.reset();
      cop_layer_.set_balance_target(balance_shift_);
    }
    return r;
  }
  // How long the measured CoP has sat on the toe / heel edge (the foot rolling there).
  // Each pin keeps the largest flat-foot capture point towards its edge (EdgePin::peak: it
  // reads low once the foot rolls).
  const double xi_now = cop_layer_.dcm();
  toe_pin_.update(cop_.valid && cop_.x > cop_layer_.toe() - RecoveryStep::kPinBand, dt_, xi_now);
  heel_pin_.update(cop_.valid && cop_.x < cop_layer_.heel() + RecoveryStep::kPinBand, dt_, -xi_now);
  const double xi_toe = std::max(xi_now, toe_pin_.peak), xi_heel = std::min(xi_now, -heel_pin_.peak);
  if (!stepped_ && !landed_stance_ && cop_layer_.on() && phase_ == Phase::DS && cop_.valid &&
      step_.wanted(xi_toe, xi_heel, cop_layer_.heel(), cop_layer_.toe(), toe_pin_.on_s, heel_pin_.on_s)) {
    const double xi = xi_toe > cop_layer_.toe() + step_.config().trigger_margin ? xi_toe : xi_heel;
    // The step starts from the reference as last applied (the layer's lean and trunk offsets
    // included); the layer is off through the step and the settling (a joint-space motion).
    step_.plan(used_ref_.q, xi, xi > 0.5 * (cop_layer_.heel() + cop_layer_.toe()) ? cop_layer_.toe() : cop_layer_.heel(), cop_layer_.omega());
    stepping_ = stepped_ = true;
    step_t0_us_ = now_us;
    ++steps_taken_;
    JointReference r;
    step_.reference(0.0, r);
    switch_phase(Phase::LSS, 0.0, 0.0, r, false);   // the left foot carries, the right swings
    return r;
  }
  return JointReference::setpoint(balance_q_);
}

JointReference ControlLoop::walk_reference(std::int64_t now_us) {
  if (!traj_) return stream_ref_;
  const double t = 1e-6 * static_cast<double>(now_us - walk_t0_us_);
  sample_ = nullptr;
  if (t > traj_->duration()) {
    walk_done_ = true;
    return JointReference::setpoint(traj_->at(traj_->duration()).ref.q);
  }
  const TrajectorySample& s = traj_->at(t);
  const auto& sws = traj_->switches();
  if (pending_switch_ < sws.size()) {
    const PhaseSwitch& sw = sws[pending_switch_];
    if (t >= sw.t_d - cfg_.early_window) {
      const bool least_jump = cfg_.switch_instant == SwitchInstant::LeastJump;
      // eq. (27) for this switching-time error holds (a switch that would violate it waits,
      // up to the bound).
      const bool condition = condition_.margin(eps_, v_cop_max_, std::abs(t - sw.t_d)) >= 0.0;
      const bool forced = t > sw.t_d + cfg_.max_switch_delay;   // the t_s bound is reached
      bool go = false;
      if (switch_on_schedule_) {
        // At t_d; least_jump: anywhere in the window where eq. (27) holds.
        go = least_jump ? condition : t >= sw.t_d;
      } else {
        // DS -> SS when the foot that lifts is unloaded; SS -> DS when the swing foot loads.
        const double fl = cop_.fz_left, fr = cop_.fz_right;
        if (sw.from == Phase::DS)
          go = (sw.to == Phase::LSS ? fr : fl) < cfg_.unload_fraction * weight_;
        else
          go = (sw.from == Phase::LSS ? fr : fl) > cfg_.load_fraction * weight_;
        go = go && condition;
      }
      // least_jump: of the ticks allowed, the first whose raw jump is within the target (the
      // incoming controller evaluated on this tick's frame, not applied).
      // When none is (the jump changes slowly over the window), the tick after the least
      // jump seen in the window: once it has grown 0.1 V above that least one.
      if (go && least_jump && !forced) {
        const double j = candidate_jump(sw.to, s.ref);
        if (window_switch_ != pending_switch_) {
          window_switch_ = pending_switch_;
          window_least_ = j;
        }
        window_least_ = std::min(window_least_, j);
        if (j > cfg_.switch_jump_target && j <= window_least_ + loop_constants::kLeastJumpRise) {
          go = false;
          ++deferred_ticks_;
        }
      }
      if (!switch_on_schedule_) {
        if (go) ++ft_switches_;
        else if (forced) ++forced_switches_;
        if (sw.from == Phase::DS && go) ++ft_liftoffs_;
        else if (sw.from == Phase::DS && forced) ++forced_liftoffs_;
      }
      go = go || forced;
      if (go) {
        switch_phase(sw.to, t, sw.t_d, s.ref);
        ++pending_switch_;
      }
    }
  }
  const bool right = cop_layer_.on() ? cop_layer_.right_frame() : phase_ == Phase::RSS;
  support_sole_x_ = right ? s.right_sole_x : s.left_sole_x;
  com_x_d_ = s.com_x;
  sample_ = &s;
  return s.ref;
}

Vec6 ControlLoop::volts_of(Phase p, int slot, const JointReference& r, ControlOutput& o, LawShift& legs,
                          LawShift& wb, PhaseGains& used) {
  JointController& c = *controllers_[static_cast<int>(p)][slot];
  if (p == Phase::DS && blend_.width > 0.0) {
    // walk.gain_blend: this tick's DS law on the blended gains, the controller's own kept.
    const PhaseGains own = c.gains();
    used = ds_gains(slot);
    c.set_gains(used);
    c.compute(frame_, r, o);
    c.set_gains(own);
  } else {
    used = c.gains();
    c.compute(frame_, r, o);
  }
  legs = LawShift{};
  wb = LawShift{};
  if (p != Phase::DS || o.fault != kFaultNone) return o.unsaturated;
  if (ds_per_leg_) legs = ds_leg_shift(models_->ds, tracking_, r, frame_);
  // The whole-body feed-forward replaces the DS model's motor reference's load part: only
  // for the paper's law (a registered controller without a motor reference has none).
  if (ds_whole_body_ && o.motor.q_link.size() == models_->ds.S.cols()) {
    whole_body_ds_reference(models_->lss, models_->rss, ds_right_share(), r, c.feedforward(), wb_scratch_, wb_ref_);
    wb = ds_whole_body_shift(models_->ds, c.feedforward(), o.motor, wb_ref_, r);
  }
  return o.unsaturated + legs.volts(used) + wb.volts(used);
}

Vec6 ControlLoop::phase_volts(const JointReference& r, ControlOutput& o) {
  LawShift legs, wb;
  return volts_of(phase_, active_, r, o, legs, wb, used_gains_);
}

Vec6 ControlLoop::hold_posture() const {
  Vec6 q = frame_.all_finite() ? frame_.q : Vec6::Zero();
  if (phase_ == Phase::DS)
    for (int i = 0; i < 3; ++i) q[i] = q[5 - i] = 0.5 * (q[i] + q[5 - i]);
  return q;
}

void ControlLoop::set_mode_local(Mode m, std::int64_t now_us) { enter(m, now_us, false); }

void ControlLoop::enter(Mode m, std::int64_t now_us, bool remote) {
  // Only CMD_RESET leaves e-stop and safe (both latch).
  if ((mode_ == Mode::Estop || mode_ == Mode::Safe) && m != Mode::Estop) return;
  if (m == Mode::Hold) hold_q_ = hold_posture();
  if (m == Mode::Balance && mode_ != Mode::Balance) {   // one step per entry
    stepped_ = stepping_ = settling_ = false;
    toe_pin_.reset();
    heel_pin_.reset();
  }
  if (m == Mode::Walk) {
    if (!traj_ && !have_stream_ref_) stream_ref_ = JointReference::setpoint(hold_posture());
    walk_t0_us_ = now_us;
    walk_done_ = false;
    pending_switch_ = 0;
    if (phase_ == Phase::DS) {   // the load's move towards the first support foot
      share_from_ = ds_right_share();
      blend_.has_prev = false;     // the gains: the DS set until the first switch's blend
      blend_.t_in = now_s_;
      plan_ds_share(0);
    }
    if (traj_) remote = false;   // playing a local file: the playback is the reference stream
  }
  mode_ = m;
  remote_ = remote;
  last_command_us_ = now_us;
  if (m != Mode::Hold) watchdog_hold_ = false;
}

void ControlLoop::handle(const InboundMsg& m, std::int64_t now_us) {
  last_command_us_ = now_us;
  if (watchdog_hold_ && m.kind != InboundMsg::kGains) {
    // A command after a watchdog hold: the operator is back; stay in hold until told.
    watchdog_hold_ = false;
  }
  switch (m.kind) {
    case InboundMsg::kOperator:
      switch (m.command) {
        case kCmdHeartbeat: break;
        case kCmdSetMode: enter(static_cast<Mode>(m.mode), now_us, true); break;
        case kCmdSetSetpoint: set_balance_setpoint(m.setpoint); break;
        case kCmdSetController: {
          // A registered controller the gains set has no gains for stays refused (the
          // status keeps showing the controller in force).
          const int slot = m.controller >= 0 ? slot_of_code_[static_cast<std::size_t>(m.controller)] : -1;
          if (slot < 0) break;
          tracking_ = m.tracking;
          for (auto& row : controllers_)
            for (auto& c : row) c->set_tracking(tracking_);
          // Bumpless, on this tick's reference (mode_output); at once when not controlling.
          const bool controlling = mode_ == Mode::Hold || mode_ == Mode::Balance || mode_ == Mode::Walk;
          if (controlling) pending_slot_ = slot == active_ ? -1 : slot;
          else active_ = slot;
          break;
        }
        case kCmdEstop:
          enter(Mode::Estop, now_us, true);
          faults_ |= kFaultEstop;
          break;
        case kCmdReset:
          faults_ = 0;
          mode_ = Mode::Idle;   // leave the latch, then hold the present posture
          enter(Mode::Hold, now_us, true);
          break;
        default: break;       // the I/O thread rejects unknown codes
      }
      break;
    case InboundMsg::kReference:
      stream_ref_ = m.reference;
      have_stream_ref_ = true;
      break;
    case InboundMsg::kGains: {
      AckRecord a;
      a.utime = now_us;
      a.request_seq = m.seq;
      const int slot = m.gains_controller >= 0 ? slot_of_code_[static_cast<std::size_t>(m.gains_controller)] : -1;
      if (slot >= 0) {
        controllers_[m.gains_phase][slot]->set_gains(m.gains);
        a.accepted = true;
      } else {
        std::snprintf(a.reason, sizeof a.reason, "controller %s has no gains in the daemon's gains file",
                      find_controller(m.gains_controller) ? find_controller(m.gains_controller)->name.c_str() : "?");
      }
      if (!q_.acks.push(a)) q_.dropped_records.fetch_add(1, std::memory_order_relaxed);
      break;
    }
  }
}

void ControlLoop::pre_check(std::uint8_t rs) {
  // Sensor faults (every frame the HAL saw since the last tick, hal.hpp FrameChecker).
  if (rs & (hal::kReadNonFinite | hal::kReadOutOfRange)) faults_ |= kFaultSensorNonFinite;
  if (rs & (hal::kReadStale | hal::kReadNoData)) faults_ |= kFaultSensorStale;
  if (rs & hal::kReadJump) faults_ |= kFaultSensorJump;
  if (rs & hal::kReadFtOutOfRange) faults_ |= kFaultFtRange;
  if (rs & hal::kReadDriverFault) faults_ |= kFaultDriver;   // the driver's named faults (hal.hpp)
  // A joint past its URDF limit by more than the tolerance: the soft stop did not hold it
  // (or the reading is wrong); either way control stops.
  if (frame_.q.allFinite()) {
    const double tol = cfg_.joint_limit_tolerance;
    for (int i = 0; i < kNumDrives; ++i)
      if (frame_.q[i] > safety_.upper[i] + tol || frame_.q[i] < safety_.lower[i] - tol)
        faults_ |= kFaultJointBeyondLimit;
  }
  if (!fatal_) fatal_ = hal_.fatal_error();
  if (fatal_) faults_ |= kFaultPlant;
  if (hal_.fallen()) faults_ |= kFaultFall;   // a simulated robot's own fall (its truth)
}

void ControlLoop::watchdog(std::int64_t now_us) {
  // Command watchdog for modes the operator drives over LCM.
  const double silent = 1e-6 * static_cast<double>(now_us - last_command_us_);
  if (remote_ && (mode_ == Mode::Balance || mode_ == Mode::Walk) && silent > cfg_.command_timeout) {
    enter(Mode::Hold, now_us, true);
    last_command_us_ = now_us - static_cast<std::int64_t>(cfg_.command_timeout * 1e6);
    watchdog_hold_ = true;
    faults_ |= kFaultWatchdog;
  } else if (watchdog_hold_ && mode_ == Mode::Hold && silent > cfg_.command_timeout + cfg_.damp_after) {
    mode_ = Mode::Damp;
    watchdog_hold_ = false;
  }
}

Vec6 ControlLoop::mode_output(std::int64_t now_us, std::uint8_t& ctrl_sat) {
  ctrl_sat = 0;
  if (mode_ != Mode::Hold && mode_ != Mode::Balance && mode_ != Mode::Walk) return Vec6::Zero();
  JointReference r = mode_ == Mode::Hold      ? JointReference::setpoint(hold_q_)
                     : mode_ == Mode::Balance ? balance_reference(now_us)
                                              : walk_reference(now_us);
  // The outer level: the CoP / ZMP feedback modifies the reference of the mode.
  if (cop_layer_.on()) {
    if (mode_ == Mode::Walk && sample_ && frame_finite_)
      cop_layer_.walk(frame_, *sample_, std::abs(v_cop_), dt_, r, ds_right_share());
    else if (mode_ == Mode::Balance && frame_finite_ && !stepping_ && !settling_ &&
             (!landed_stance_ || step_.config().stance_layer))
      cop_layer_.balance(frame_, std::abs(v_cop_), dt_, r);
    else
      cop_layer_.reset();
  }
  if (mode_ != Mode::Walk) {
    support_sole_x_ = 0.0;
    const Phase wp = phase_ == Phase::RSS ? Phase::RSS : Phase::LSS;
    const FlexibleJointModel& fm = models_->model(wp);
    com_x_d_ = com_position(fm.rigid, *data_[static_cast<int>(wp)], to_model_coordinates(fm, r.q))[0];
  }
  used_ref_ = r;
  if (pending_slot_ >= 0) {   // an operator's controller switch, bumpless on this reference
    transfer(phase_, pending_slot_, r);
    pending_slot_ = -1;
  }
  const Vec6 ds_legs = phase_volts(r, out_) - out_.unsaturated;
  if (out_.fault != kFaultNone) faults_ |= kFaultController;
  ctrl_sat = out_.saturated;
  const Vec6 v = out_.volts + ds_legs + bump_;
  bump_ *= bump_decay_;
  return v;
}

bool ControlLoop::started(std::uint8_t rs) {
  // Start-up: until the first frame arrives (robot HAL) command 0 V and wait; the mode's
  // posture is taken from the first frame.
  if (have_frame_) return true;
  if (rs & hal::kReadNoData) {
    if (!hal_.write(Vec6::Zero())) faults_ |= kFaultHalWrite;
    last_volts_.setZero();
    return false;
  }
  have_frame_ = true;
  if (mode_ == Mode::Hold) hold_q_ = hold_posture();
  return true;
}

Vec6 ControlLoop::post_check(const Vec6& desired, std::uint8_t ctrl_sat, std::uint8_t& sat, std::uint8_t& slew) {
  // What the rule of the mode now in force lets through (a controller fault has already
  // moved it to safe).
  sat = 0;
  slew = 0;
  bool soft = false;
  Vec6 cmd;
  const OutputRule post = output_rule(mode_, shutdown_);
  if (post == OutputRule::Controlled) {
    cmd = safety_.apply(desired, frame_, last_volts_, sat, slew, soft);
    sat |= ctrl_sat;   // saturated: the controller's law or the safety chain hit the limit
  } else if (post == OutputRule::RampToZero) {
    cmd = safety_.ramp_to_zero(last_volts_, slew);
  } else {
    cmd = mode_ == Mode::Estop ? Vec6::Zero() : safety_.safe_output(frame_.theta_dot, cfg_.safe_damping, sat);
  }
  if (soft) faults_ |= kFaultJointLimit;
  else faults_ &= ~kFaultJointLimit;
  return cmd;
}

void ControlLoop::end_of_walk(std::int64_t now_us) {
  // End of the trajectory: hold its final posture in double support.
  if (phase_ != Phase::DS) {
    const Vec6 q_end = traj_ ? traj_->at(traj_->duration()).ref.q : hold_posture();
    switch_phase(Phase::DS, 0.0, 0.0, JointReference::setpoint(q_end), false);
  }
  enter(Mode::Hold, now_us, false);
}

void ControlLoop::tick(std::int64_t now_us) {
  ++tick_;
  now_s_ = 1e-6 * static_cast<double>(now_us);
  jump_this_tick_ = 0.0;
  const std::uint8_t rs = hal_.read(frame_, now_us);
  frame_finite_ = frame_.all_finite();   // the frame stays as read through the tick
  // Operator inbox: a bounded number of messages per tick.
  InboundMsg m;
  for (int k = 0; k < 16 && q_.inbox.pop(m); ++k) handle(m, now_us);
  if (!started(rs)) return;

  // 1. Safety pre-check -> the mode the faults allow (safety_policy.hpp decides).
  pre_check(rs);
  mode_ = mode_under_faults(mode_, faults_);
  watchdog(now_us);

  // 2. The mode.
  estimate_cop();
  std::uint8_t ctrl_sat = 0;
  const OutputRule rule = output_rule(mode_, shutdown_);
  const Vec6 desired = rule == OutputRule::Controlled ? mode_output(now_us, ctrl_sat) : Vec6::Zero();
  if (rule == OutputRule::Controlled) mode_ = mode_under_faults(mode_, faults_);   // controller fault

  // 3. Safety post-check, then the HAL.
  std::uint8_t sat = 0, slew = 0;
  const Vec6 cmd = post_check(desired, ctrl_sat, sat, slew);
  if (!hal_.write(cmd)) {
    faults_ |= kFaultHalWrite;
    mode_ = mode_under_faults(mode_, faults_);   // the records of this tick show it
  }
  last_volts_ = cmd;
  last_sat_ = sat;

  queue_records(now_us, cmd, sat, slew);
  if (mode_ == Mode::Walk && walk_done_) end_of_walk(now_us);
  if (tick_ % status_every_ == 0) publish_status(now_us);
}

void ControlLoop::queue_records(std::int64_t now_us, const Vec6& cmd, std::uint8_t sat, std::uint8_t slew) {
  TickRecord rec;
  rec.utime = now_us;
  rec.seq = tick_;
  rec.frame = frame_;
  rec.volts = cmd;
  rec.saturated = sat;
  rec.slew_limited = slew;
  rec.mode = static_cast<std::int8_t>(mode_);
  rec.phase = static_cast<std::int8_t>(phase_);
  rec.q_d = used_ref_.q;
  rec.qd_d = used_ref_.qd;
  rec.com_x_d = com_x_d_;
  if (frame_finite_) {
    // The CoM uses the single-support model of the foot at the origin with both legs'
    // measured angles: in double support the feet may be apart, which the lumped DS model
    // cannot place (with equal legs the two agree, tests/cpp/test_dynamics.cpp).
    // (The CoP layer's estimate has it when its frame was this model's, of this posture.)
    const Phase wp = phase_ == Phase::RSS ? Phase::RSS : Phase::LSS;
    const FlexibleJointModel& fm = models_->model(wp);
    Vec2 c;
    if (!cop_layer_.on() || !cop_layer_.estimated_com(wp == Phase::RSS, frame_.q, c))
      c = com_position(fm.rigid, *data_[static_cast<int>(wp)], to_model_coordinates(fm, frame_.q));
    rec.com_x = support_sole_x_ + c[0];
    rec.com_z = c[1];
  }
  rec.cop_valid = cop_.valid;
  rec.cop_x = cop_.valid ? support_sole_x_ + cop_.x : 0.0;
  rec.support_sole_x = support_sole_x_;
  rec.margin = margin_;
  rec.jump = jump_this_tick_;
  if (!q_.ticks.push(rec)) q_.dropped_records.fetch_add(1, std::memory_order_relaxed);
}

void ControlLoop::record_timing(double period_us, double compute_us, std::int64_t missed) {
  stats_.period.add(period_us);
  stats_.jitter.add(std::abs(period_us - period_us_));
  stats_.compute.add(compute_us);
  ++stats_.ticks;
  stats_.misses += missed;
}

void ControlLoop::publish_status(std::int64_t now_us) {
  StatusRecord s;
  s.utime = now_us;
  s.seq = ++status_seq_;
  s.phase = static_cast<std::int8_t>(phase_);
  s.controller = slot_info_[active_]->code;
  s.mode = static_cast<std::int8_t>(mode_);
  s.tracking = tracking_;
  s.cop_x = cop_.valid ? cop_.x : 0.0;
  s.cop_valid = cop_.valid;
  s.switching_margin = margin_;
  s.switch_count = switch_count_;
  s.last_switch_voltage_jump = last_jump_;
  s.period_p50_us = stats_.period.quantile(0.5);
  s.period_p99_us = stats_.period.quantile(0.99);
  s.period_max_us = stats_.period.max();
  s.jitter_p99_us = stats_.jitter.quantile(0.99);
  s.compute_p50_us = stats_.compute.quantile(0.5);
  s.compute_p99_us = stats_.compute.quantile(0.99);
  s.compute_max_us = stats_.compute.max();
  s.deadline_misses = stats_.misses;
  s.ticks = tick_;
  s.fault_flags = faults_;
  s.rejected_messages = q_.rejected.load(std::memory_order_relaxed);
  s.sensor_gaps = hal_.counters().seq_gaps;
  s.saturated_mask = last_sat_;
  s.hal_state = static_cast<std::uint8_t>(hal_.state());
  s.driver_faults = hal_.driver_faults();
  if (!q_.status.push(s)) q_.dropped_records.fetch_add(1, std::memory_order_relaxed);
  stats_.clear_interval();
}

}  // namespace coman::daemon
