// One tick of coman_daemon (docs/daemon.md): read the HAL, check the frame, apply
// the operator's inbox, pick the reference of the mode, run the phase's controller, pass
// the safety chain (joint-limit soft stop, saturation, per-tick slew limit), write the
// HAL and queue the records for the I/O thread.  No allocation, lock or I/O here (the
// HAL's own I/O aside): everything it needs is sized at construction.
#pragma once

#include <array>
#include <memory>

#include "coman/core/coman_models.hpp"
#include "coman/core/controller_registry.hpp"
#include "coman/core/cop.hpp"
#include "coman/core/gains.hpp"
#include "coman/hal/hal.hpp"
#include "cop_layer.hpp"
#include "recovery_step.hpp"
#include "daemon_config.hpp"
#include "gain_blend.hpp"
#include "loop_stats.hpp"
#include "messages.hpp"
#include "safety_policy.hpp"
#include "switch_jump.hpp"
#include "trajectory_file.hpp"

namespace coman::daemon {

// The post-check: what reaches the HAL under each output rule (safety_policy.hpp).
struct SafetyChain {
  Vec6 lower = Vec6::Zero(), upper = Vec6::Zero();   // joint limits, drive order (rad)
  double margin = 0.05, gain = 100.0, voltage = 24.0, slew = 1.0;
  // OutputRule::Controlled: soft stop, saturation, slew limit, in that order.  Returns the
  // command to send; fills the masks.  `prev` is the last command sent.
  Vec6 apply(const Vec6& desired, const SensorFrame& s, const Vec6& prev, std::uint8_t& saturated,
             std::uint8_t& slewed, bool& soft_stop_active) const;
  // OutputRule::RampToZero: each drive one slew step toward 0 V from `prev`, never past it
  // and never away from it.
  Vec6 ramp_to_zero(const Vec6& prev, std::uint8_t& slewed) const;
  // OutputRule::SafeOutput: -damping * theta_dot (0 V with damping 0), saturated; a
  // non-finite velocity gives 0 V on that drive.
  Vec6 safe_output(const Vec6& theta_dot, double damping, std::uint8_t& saturated) const;
};

class ControlLoop {
 public:
  ControlLoop(const DaemonConfig& cfg, std::shared_ptr<const ComanModels> models,
              const GainSet& gains, hal::Hal& hal, Queues& queues);

  // One control period at time now_us (microseconds).
  void tick(std::int64_t now_us);
  // Timing of the tick that just ran (the runner measures it).
  // missed: deadlines this tick overran (the runner's count, so that the status message and
  // the run summary agree).
  void record_timing(double period_us, double compute_us, std::int64_t missed);

  // Ramp every drive to 0 V (slew-limited, |V| never growing) and then report finished():
  // at most ceil(limits.voltage / limits.slew_v_per_tick) + 1 ticks in any mode.
  void request_shutdown() { shutdown_ = true; }
  bool finished() const { return shutdown_ && last_volts_.cwiseAbs().maxCoeff() == 0.0; }
  // Non-null once the HAL's backend reported that it cannot go on (the run must end).
  const char* fatal_error() const { return fatal_; }

  Mode mode() const { return mode_; }
  Phase phase() const { return phase_; }
  // The active controller (its registry entry; code() is the wire code of the status).
  const ControllerInfo& controller() const { return *slot_info_[active_]; }
  // The controllers this loop can switch to: those the gains set has gains for.
  const std::vector<const ControllerInfo*>& controllers() const { return slot_info_; }
  std::int32_t faults() const { return faults_; }
  const Vec6& last_volts() const { return last_volts_; }
  const SensorFrame& last_frame() const { return frame_; }
  std::int64_t ticks() const { return tick_; }
  LoopStats& stats() { return stats_; }
  const hal::Hal& hal() const { return hal_; }

  // Local (command-line) mode changes, before the loop starts.
  void set_mode_local(Mode m, std::int64_t now_us);
  void set_balance_setpoint(const Vec6& q) {
    balance_q_ = q;
    landed_stance_ = false;
  }
  // Walking: the trajectory played in walk mode (owned by the caller, outlives the loop).
  void set_trajectory(const Trajectory* t) { traj_ = t; }
  const CopEstimate& cop() const { return cop_; }
  std::int64_t switch_count() const { return switch_count_; }
  double last_switch_jump() const { return last_jump_; }
  double max_switch_jump() const { return max_jump_; }
  double switching_margin() const { return margin_; }
  std::int64_t switch_violations() const { return violations_; }
  // Walking on the FT sensors (walk.switch_on forces): the switches their condition and eq. (27)
  // triggered inside the window, and those forced at its end (t_d + max_switch_delay).
  std::int64_t ft_switches() const { return ft_switches_; }
  std::int64_t forced_switches() const { return forced_switches_; }
  // ... of them the lift-offs (DS -> SS).
  std::int64_t ft_liftoffs() const { return ft_liftoffs_; }
  std::int64_t forced_liftoffs() const { return forced_liftoffs_; }
  // The last switch's raw jump split into its parts (switch_jump.hpp), per drive.
  const SwitchJumpTerms& last_switch_terms() const { return terms_; }
  // Ticks the least_jump rule (walk.switch_instant) has held switches back, over the run.
  std::int64_t switch_deferred_ticks() const { return deferred_ticks_; }
  bool walk_finished() const { return walk_done_; }
  const CopLayer& cop_layer() const { return cop_layer_; }
  // The double-support law in force (walk.ds_law, walk.ds_feedforward).
  bool ds_per_leg() const { return ds_per_leg_; }
  bool ds_whole_body() const { return ds_whole_body_; }
  // The right foot's share of the load the whole-body DS feed-forward uses now (0: the left
  // foot carries all, as the LSS model has it; 1: the right; ds_whole_body.hpp).
  double ds_right_share() const;
  // Balance: recovery steps taken (cop_feedback.recovery_step) and whether one is under way.
  std::int64_t recovery_steps() const { return steps_taken_; }
  bool stepping() const { return stepping_; }
  // ... and whether the settling after its touchdown is under way.
  bool settling() const { return settling_; }
  const RecoveryStep& recovery_step() const { return step_; }
  // walk.gain_blend: the weights of the previous / next single support's gains in the DS
  // controller's now (0, 0 outside DS or with the option off).
  GainBlendWeights gain_blend_weights_now() const;

 private:
  void handle(const InboundMsg& m, std::int64_t now_us);
  // Safety pre-check: the frame's status bits and the loop's own checks -> latched faults.
  void pre_check(std::uint8_t read_status);
  void watchdog(std::int64_t now_us);
  // Start-up: false (0 V written) until the backend has delivered a first frame.
  bool started(std::uint8_t read_status);
  // The safety post-check of the output rule in force: the command to write, its masks;
  // the joint-limit soft stop's fault bit is live.
  Vec6 post_check(const Vec6& desired, std::uint8_t ctrl_saturated, std::uint8_t& sat, std::uint8_t& slew);
  // The trajectory's end: back to double support, holding its final posture.
  void end_of_walk(std::int64_t now_us);
  // The mode's demand before the post-check (controller output in hold/balance/walk).
  Vec6 mode_output(std::int64_t now_us, std::uint8_t& ctrl_saturated);
  void queue_records(std::int64_t now_us, const Vec6& cmd, std::uint8_t sat, std::uint8_t slew);
  void enter(Mode m, std::int64_t now_us, bool remote);
  Vec6 hold_posture() const;   // current link posture (legs averaged in DS)
  JointController& active() { return *controllers_[static_cast<int>(phase_)][active_]; }
  void publish_status(std::int64_t now_us);
  // The active controller's output on r (unsaturated in o), with the per-leg DS term when
  // the feet may be apart (ds_legs.hpp).
  Vec6 phase_volts(const JointReference& r, ControlOutput& o);
  // Controller `slot` of phase p on r (unsaturated, in o), with its per-leg DS term (legs)
  // and its whole-body DS feed-forward term (wb), on the gains `used` (in DS the gain blend's,
  // walk.gain_blend; else the controller's own).
  Vec6 volts_of(Phase p, int slot, const JointReference& r, ControlOutput& o, LawShift& legs, LawShift& wb,
                PhaseGains& used);
  // The gains the DS controller `slot` runs with now (gain_blend.hpp; its own when off).
  PhaseGains ds_gains(int slot) const;
  // The load's move over a double support just entered (whole-body DS feed-forward): from the
  // foot it was on towards the support foot of the next trajectory switch at index `next`
  // that leaves DS, reached by its t_d - early_window; none: to half on each foot.
  void plan_ds_share(std::size_t next);
  // The raw jump a switch to phase `to` would cause on this tick's frame and reference r:
  // the incoming controller evaluated, not applied (walk.switch_instant least_jump).
  double candidate_jump(Phase to, const JointReference& r);
  void estimate_cop();
  JointReference walk_reference(std::int64_t now_us);
  // Balance: the setpoint, or the recovery step's reference while one is under way.
  JointReference balance_reference(std::int64_t now_us);
  // scheduled: a switch of the trajectory, judged by the switching condition (eqs. 26-27);
  // false for the return to DS at the end of a walk.
  void switch_phase(Phase to, double t, double t_d, const JointReference& r, bool scheduled = true);
  // Hands control to `to` (phase, controller slot) bumplessly on reference r: the new
  // controller is activated with the old one's demand and the difference joins the transfer
  // offset.  Returns the voltage jump the switch would have caused.
  double transfer(Phase to, int slot, const JointReference& r);

  DaemonConfig cfg_;
  std::shared_ptr<const ComanModels> models_;
  hal::Hal& hal_;
  Queues& q_;
  // [phase][slot]: a controller per phase for each controller the gains set names, built at
  // construction through the registry; the loop holds them through the interface.
  std::array<std::vector<std::unique_ptr<JointController>>, 3> controllers_;
  std::vector<const ControllerInfo*> slot_info_;
  std::array<std::int8_t, 128> slot_of_code_{};   // wire code -> slot, -1: no gains for it
  int active_ = 0;
  int pending_slot_ = -1;          // a controller switch waiting for this tick's reference
  SafetyChain safety_;

  Mode mode_ = Mode::Idle;
  Phase phase_ = Phase::DS;
  bool tracking_ = true;
  bool remote_ = false;            // mode entered over LCM (watchdog applies)
  bool watchdog_hold_ = false;
  bool shutdown_ = false;
  bool have_frame_ = false;        // a sensor frame has arrived (robot HAL start-up)
  std::int64_t last_command_us_ = 0;
  std::int32_t faults_ = 0;        // latched until CMD_RESET (except joint limit: live)
  const char* fatal_ = nullptr;    // the backend's reason it cannot go on
  Vec6 hold_q_ = Vec6::Zero(), balance_q_ = Vec6::Zero();
  JointReference stream_ref_;
  bool have_stream_ref_ = false;
  SensorFrame frame_;
  bool frame_finite_ = false;       // frame_.all_finite(), taken once per tick after the read
  Vec6 last_volts_ = Vec6::Zero();
  std::uint8_t last_sat_ = 0;
  ControlOutput out_;
  LoopStats stats_;
  std::int64_t tick_ = 0, status_every_ = 20, status_seq_ = 0;
  // Per-tick constants of the rate (computed once in the constructor).
  double dt_ = 1e-3, period_us_ = 1e3;
  // loop_constants.hpp: the time constants these come from.
  double bump_decay_ = 1.0;       // bumpless-transfer offset
  double cop_speed_alpha_ = 1.0;  // CoP speed filter
  double cop_speed_decay_ = 1.0;  // CoP speed bound
  bool switch_on_schedule_ = true;

  // Walking.
  const Trajectory* traj_ = nullptr;
  std::int64_t walk_t0_us_ = 0;
  bool walk_done_ = false;
  std::array<std::unique_ptr<PlanarData>, 3> data_;
  CopEstimate cop_;
  SupportPolygon foot_;
  SwitchingCondition condition_;
  double cop_prev_ = std::numeric_limits<double>::quiet_NaN(), v_cop_ = 0.0, v_cop_max_ = 0.0;
  double eps_ = 0.0, margin_ = 0.0, last_jump_ = 0.0, max_jump_ = 0.0, weight_ = 0.0;
  std::int64_t switch_count_ = 0, violations_ = 0, ft_switches_ = 0, forced_switches_ = 0;
  std::int64_t ft_liftoffs_ = 0, forced_liftoffs_ = 0;
  ControlOutput other_, from_out_, to_out_;
  SwitchJumpTerms terms_;
  std::int64_t deferred_ticks_ = 0;
  std::size_t window_switch_ = static_cast<std::size_t>(-1);   // the switch whose window is open
  double window_least_ = 0.0;        // the least candidate jump seen in that window (V)
  bool rates_ = false;               // the feed-forward's rates term (switch_jump.hpp)
  CopLayer cop_layer_;                    // the CoP / ZMP feedback above the controllers
  RecoveryStep step_;                     // balance: the recovery step
  bool stepping_ = false, stepped_ = false, settling_ = false;
  // The balance posture is a recovery step's landed stance (feet apart): the CoP layer's
  // standing law (one lean for the legs in contact) and the step's plan (the right foot
  // swinging from beside the left) assume the feet together, so both stay off until a new
  // balance set-point (docs/daemon.md, "Recovery step"); leaving and re-entering balance
  // keeps it.
  bool landed_stance_ = false;
  std::int64_t step_t0_us_ = 0, steps_taken_ = 0;
  double balance_shift_ = 0.0;   // the CoP layer's target after the step (landed foot's frame)
  EdgePin toe_pin_, heel_pin_;   // balance: the CoP on the toe / heel edge (the step's trigger)
  const TrajectorySample* sample_ = nullptr;   // this tick's trajectory sample (walk)
  JointReference used_ref_;
  std::size_t pending_switch_ = 0;   // index of the next trajectory switch
  Vec6 bump_ = Vec6::Zero();         // bumpless-transfer offset, decays after a switch
  double support_sole_x_ = 0.0, com_x_d_ = 0.0, jump_this_tick_ = 0.0;
  // The double-support law (walk.ds_law, walk.ds_feedforward) and the whole-body DS
  // feed-forward's load share schedule (loop time, s); its references are sized here.
  bool ds_per_leg_ = false, ds_whole_body_ = false;
  MotorReference wb_ref_, wb_scratch_;
  // walk.gain_blend: the DS gains' blend with the neighbouring SS phases' (gain_blend.hpp).
  GainBlendPlan blend_;
  PhaseGains from_gains_, to_gains_, used_gains_;
  double now_s_ = 0.0, share_from_ = 0.5, share_to_ = 0.5, share_t0_ = 0.0, share_t1_ = 0.0;
};

}  // namespace coman::daemon
