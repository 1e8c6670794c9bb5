// The daemon's tick without LCM: safety checks trip (saturation, slew, soft stop,
// watchdog, stale and non-finite sensors, e-stop latch), mode changes are bumpless, and
// the loop body does not allocate.
#include <gtest/gtest.h>

#include <fstream>

#include "alloc_counter.hpp"
#include "daemon_rig.hpp"
#include "rt_runner.hpp"
#include "trajectory_file.hpp"

using namespace coman;
using namespace coman::daemon;

using coman::test::Rig;
using coman::test::ScriptedBackend;

TEST(DaemonLoop, HoldsTheRobotAndEveryCommandIsBoundedAndSlewLimited) {
  Rig r;
  r.loop->set_mode_local(Mode::Hold, 0);
  r.run(2.0);
  EXPECT_EQ(r.loop->mode(), Mode::Hold);
  EXPECT_LT(r.loop->last_frame().q.cwiseAbs().maxCoeff(), 0.01);
  // A large balance step: saturation and slew engage, never exceeded.
  Vec6 sp;
  sp << 0.15, 0.4, -0.25, -0.25, 0.4, 0.15;
  r.loop->set_balance_setpoint(sp);
  r.loop->set_mode_local(Mode::Balance, r.now);   // local: no operator watchdog
  r.run(4.0);
  EXPECT_LE(r.max_abs, 24.0);
  EXPECT_LE(r.max_step, r.cfg.slew_v_per_tick + 1e-12);
  EXPECT_GT(r.max_step, 0.5 * r.cfg.slew_v_per_tick);   // the slew limit was reached
  EXPECT_LT((r.loop->last_frame().q - sp).cwiseAbs().maxCoeff(), 0.02)
      << r.loop->last_frame().q.transpose() << " mode " << mode_name(r.loop->mode());
}

TEST(DaemonLoop, ModeChangesAreBumpless) {
  Rig r("B");
  r.loop->set_mode_local(Mode::Hold, 0);
  r.run(1.0);
  for (Mode m : {Mode::Balance, Mode::Hold, Mode::Idle, Mode::Hold, Mode::Balance}) {
    r.send(r.op(kCmdSetMode, m));
    const Vec6 before = r.loop->last_volts();
    r.run(0.001);
    EXPECT_LE((r.loop->last_volts() - before).cwiseAbs().maxCoeff(), r.cfg.slew_v_per_tick + 1e-12);
    r.run(0.5);
  }
  EXPECT_LE(r.max_step, r.cfg.slew_v_per_tick + 1e-12);
}

TEST(DaemonLoop, NonFiniteSensorGoesSafeWithinOneTick) {
  Rig r;
  r.loop->set_mode_local(Mode::Hold, 0);
  r.run(0.5);
  r.backend->nan_ = true;
  r.run(0.001);
  EXPECT_EQ(r.loop->mode(), Mode::Safe);
  EXPECT_TRUE(r.loop->faults() & daemon::kFaultSensorNonFinite);
  EXPECT_TRUE(r.backend->last_written.allFinite());
  r.run(0.1);   // ramps to zero volts and stays there (latched) ...
  EXPECT_EQ(r.loop->last_volts().norm(), 0.0);
  r.backend->nan_ = false;
  r.run(0.1);
  EXPECT_EQ(r.loop->mode(), Mode::Safe);
  r.send(r.op(kCmdSetMode, Mode::Balance));   // ... a mode command does not unlatch it
  r.run(0.01);
  EXPECT_EQ(r.loop->mode(), Mode::Safe);
  r.send(r.op(kCmdReset));                    // a reset does
  r.run(0.01);
  EXPECT_EQ(r.loop->mode(), Mode::Hold);
  EXPECT_EQ(r.loop->faults() & daemon::kFaultSensorNonFinite, 0);
}

// A set-point far from the posture drives the controller into its voltage limit; the
// records say so (the controller clips before the safety chain sees the command).
TEST(DaemonLoop, ControllerSaturationIsReported) {
  Rig r("A");
  r.loop->set_mode_local(Mode::Hold, 0);
  r.run(0.2);
  Vec6 sp;
  sp << -0.5, 0.8, -0.4, -0.4, 0.8, -0.5;
  r.loop->set_balance_setpoint(sp);
  r.loop->set_mode_local(Mode::Balance, r.now);
  bool reported = false;
  for (int i = 0; i < 300 && !reported; ++i) {
    r.loop->tick(r.now);
    r.now += 1000;
    TickRecord t;
    while (r.q->ticks.pop(t)) reported = reported || t.saturated != 0;
  }
  EXPECT_TRUE(reported);
}

// A bad frame gives no CoP estimate: the records must not carry the last good one as valid.
TEST(DaemonLoop, NonFiniteSensorInvalidatesTheCopEstimate) {
  Rig r;
  r.loop->set_mode_local(Mode::Hold, 0);
  r.run(0.5);
  ASSERT_TRUE(r.loop->cop().valid);   // standing: the feet carry the weight
  r.backend->nan_ = true;
  r.run(0.001);
  EXPECT_FALSE(r.loop->cop().valid);
}

// The thread's real-time set-up is complete with SCHED_FIFO; memory locking is process-wide
// and checked by the caller (it was once required here too, where nothing could set it, so
// --require-rt always refused to start).
TEST(RtSetup, CompleteWithFifoScheduling) {
  RtSetup r;
  EXPECT_FALSE(r.complete());
  r.fifo = true;
  EXPECT_TRUE(r.complete());
}

TEST(DaemonLoop, StaleSensorGoesSafe) {
  Rig r;
  r.loop->set_mode_local(Mode::Hold, 0);
  r.run(0.2);
  r.backend->freeze_seq_ = true;
  const int limit_ticks = static_cast<int>(r.cfg.sensor_timeout * r.cfg.rate_hz);
  r.run(0.001 * limit_ticks);
  EXPECT_EQ(r.loop->mode(), Mode::Hold);      // not yet stale
  r.run(0.002);
  EXPECT_EQ(r.loop->mode(), Mode::Safe);
  EXPECT_TRUE(r.loop->faults() & daemon::kFaultSensorStale);
}

TEST(DaemonLoop, EstopLatchesUntilReset) {
  Rig r;
  r.loop->set_mode_local(Mode::Hold, 0);
  r.run(0.5);
  r.send(r.op(kCmdEstop));
  r.run(0.1);
  EXPECT_EQ(r.loop->mode(), Mode::Estop);
  EXPECT_EQ(r.loop->last_volts().norm(), 0.0);
  r.send(r.op(kCmdSetMode, Mode::Balance));
  r.run(0.1);
  EXPECT_EQ(r.loop->mode(), Mode::Estop);
  r.send(r.op(kCmdReset));
  r.run(0.01);
  EXPECT_EQ(r.loop->mode(), Mode::Hold);
}

TEST(DaemonLoop, WatchdogHoldsThenDamps) {
  Rig r;
  r.loop->set_mode_local(Mode::Hold, 0);
  r.run(0.2);
  r.send(r.op(kCmdSetMode, Mode::Balance));
  r.run(r.cfg.command_timeout * 0.5);
  EXPECT_EQ(r.loop->mode(), Mode::Balance);
  r.send(r.op(kCmdHeartbeat));                // keeps it alive
  r.run(r.cfg.command_timeout * 0.9);
  EXPECT_EQ(r.loop->mode(), Mode::Balance);
  r.run(r.cfg.command_timeout * 0.2);         // silence beyond the timeout
  EXPECT_EQ(r.loop->mode(), Mode::Hold);
  EXPECT_TRUE(r.loop->faults() & daemon::kFaultWatchdog);
  r.run(r.cfg.damp_after + 0.01);
  EXPECT_EQ(r.loop->mode(), Mode::Damp);
}

TEST(DaemonLoop, JointLimitSoftStop) {
  // A local set-point past the knee's lower limit (-10 deg): the soft stop (a spring from
  // `soft_stop_margin` inside the limit) holds the knee near the limit; without it the knee
  // goes to the set-point.  Each run: 0.2 s hold, then 3 s of balance at that set-point.
  auto balance_past_the_knee_limit = [](Rig& r) {
    r.loop->set_mode_local(Mode::Hold, 0);
    r.run(0.2);
    Vec6 sp = Vec6::Zero();
    sp[kLK] = sp[kRK] = -0.4;
    r.loop->set_balance_setpoint(sp);
    r.loop->set_mode_local(Mode::Balance, r.now);
    r.run(3.0);
  };
  double knee[2];
  for (int on = 0; on < 2; ++on) {
    // Off: no soft stop, and the knee may pass its limit unstopped (past limit + tolerance
    // is a fault, below).
    Rig r("A", [on](DaemonConfig& c) {
      if (!on) c.soft_stop_gain = 0.0, c.joint_limit_tolerance = 0.5;
    });
    balance_past_the_knee_limit(r);
    knee[on] = r.loop->last_frame().q[kLK];
    EXPECT_TRUE(r.loop->faults() & daemon::kFaultJointLimit);   // the limit zone was entered
  }
  const double lower = coman::test::stock_models()->lss.rigid.lower[kLK];
  EXPECT_GT(knee[1], lower - 0.02);
  EXPECT_LT(knee[0], lower - 0.15);
  // Without the soft stop but with the default tolerance, the knee passing its limit by
  // more than the tolerance stops control: safe, 0 V, latched.
  Rig r("A", [](DaemonConfig& c) { c.soft_stop_gain = 0.0; });
  balance_past_the_knee_limit(r);
  EXPECT_EQ(r.loop->mode(), Mode::Safe);
  EXPECT_TRUE(r.loop->faults() & daemon::kFaultJointBeyondLimit);
  EXPECT_EQ(r.loop->last_volts().norm(), 0.0);
}

TEST(DaemonLoop, GainsUpdateIsAppliedAndAcknowledged) {
  Rig r;
  r.loop->set_mode_local(Mode::Hold, 0);
  r.run(0.1);
  InboundMsg g;
  g.kind = InboundMsg::kGains;
  g.seq = 77;
  g.gains_phase = static_cast<std::int8_t>(Phase::DS);
  g.gains_controller = static_cast<std::int8_t>(ControllerType::A);
  g.gains = r.gains.get(Phase::DS, ControllerType::A);
  g.gains.K_m1 *= 1.1;
  r.send(g);
  r.run(0.01);
  AckRecord a;
  ASSERT_TRUE(r.q->acks.pop(a));
  EXPECT_EQ(a.request_seq, 77);
  EXPECT_TRUE(a.accepted);
}

TEST(DaemonLoop, StatusCarriesTimingAndFaults) {
  Rig r;
  r.loop->set_mode_local(Mode::Hold, 0);
  for (int i = 0; i < 100; ++i) {
    r.loop->record_timing(1000.0 + (i % 7), 20.0 + (i % 3), false);
    r.run(0.001);
  }
  EXPECT_EQ(r.last_status.mode, static_cast<std::int8_t>(Mode::Hold));
  EXPECT_GT(r.last_status.ticks, 0);
  EXPECT_GE(r.last_status.period_p50_us, 1000.0);
  EXPECT_LE(r.last_status.period_p50_us, 1008.0);
  EXPECT_EQ(r.last_status.fault_flags, 0);
  r.backend->nan_ = true;   // a fault reaches the status message
  r.run(0.05);
  EXPECT_TRUE(r.last_status.fault_flags & daemon::kFaultSensorNonFinite);
  EXPECT_EQ(r.last_status.mode, static_cast<std::int8_t>(Mode::Safe));
}

TEST(DaemonLoop, LoopBodyDoesNotAllocate) {
  Rig r("B");
  r.loop->set_mode_local(Mode::Hold, 0);
  r.run(0.1);
  Vec6 sp;
  sp << 0.1, 0.2, -0.1, -0.1, 0.2, 0.1;
  r.loop->set_balance_setpoint(sp);
  r.loop->set_mode_local(Mode::Balance, r.now);
  long n = 0;
  {
    coman::test::AllocCounter c;
    r.run_as_the_runner(3000);
    n = c.count();
  }
  EXPECT_EQ(n, 0);
  // The counter itself works (see test_no_alloc_dynamics); the loop did run the controller.
  EXPECT_EQ(r.loop->mode(), Mode::Balance);
}

// A 1 s trajectory file standing still with a DS -> LSS -> DS schedule (its ZMP column:
// zmp_x, which the robot standing still does not have unless zmp_x = 0).
// posture: the file's q in drive order (default straight legs, where gravity has no torque).
std::string standing_walk_file(double zmp_x = 0.0, const Vec6& posture = Vec6::Zero(),
                               const std::string& name = "walk_alloc.csv") {
  const std::string path = coman::test::scratch_path(name);
  std::ofstream f(path);
  f << "t,phase";
  for (const char* pre : {"q_", "qd_", "qdd_", "q3_", "q4_"})
    for (const char* d : kDriveNames) f << "," << pre << d;
  f << ",com_x,com_z,zmp_x,left_sole_x,right_sole_x\n";
  for (int k = 0; k <= 1000; ++k) {
    const double t = 1e-3 * k;
    f << t << "," << (t >= 0.3 && t < 0.6 ? "LSS" : "DS");
    for (int i = 0; i < 6; ++i) f << "," << posture[i];
    for (int i = 6; i < 30; ++i) f << ",0";
    f << ",0,0.35," << zmp_x << ",0,0\n";
  }
  return path;
}

// Starts a walk of `traj` on the rig and counts what 1.2 s of the runner's ticks allocate.
long walk_allocations(coman::test::Rig& r, const Trajectory& traj) {
  r.loop->set_trajectory(&traj);
  r.run(0.05);
  coman::test::AllocCounter c;
  r.loop->set_mode_local(Mode::Walk, r.now);
  r.run_as_the_runner(1200);
  return c.count();
}

// Walk mode with phase switches (FSM, bumpless transfer, the SS controllers, the plant's
// model switch) allocates nothing either.
TEST(DaemonLoop, WalkWithPhaseSwitchesDoesNotAllocate) {
  const Trajectory traj = Trajectory::load(standing_walk_file());
  ASSERT_EQ(traj.switches().size(), 2u);
  Rig r("A");
  EXPECT_EQ(walk_allocations(r, traj), 0);
  EXPECT_EQ(r.loop->switch_count(), 2);   // DS -> LSS -> DS happened
  EXPECT_TRUE(r.loop->walk_finished() || r.loop->mode() == Mode::Hold);
}

// walk.switch_instant least_jump evaluates the incoming controller on the ticks of the
// window where the switch is allowed (here the standing robot's eq. (27) allows it at t_d;
// the walk deferrals are tests/python/test_switch_jumps.py's): still nothing allocated.
TEST(DaemonLoop, LeastJumpSwitchingDoesNotAllocate) {
  const Trajectory traj = Trajectory::load(standing_walk_file());
  Rig r("A", [](DaemonConfig& c) {
    c.switch_instant = "least_jump";
    c.switch_jump_target = 0.0;
    c.switch_on = "schedule";
  });
  EXPECT_EQ(walk_allocations(r, traj), 0);
  EXPECT_EQ(r.loop->switch_count(), 2);
}

// walk.ds_law per_leg and walk.ds_feedforward whole_body (issue 13) selected on the reduced
// plant with the CoP layer off: the walk's DS ticks (per-leg term, two SS models' motor
// references) and switches allocate nothing.
TEST(DaemonLoop, PerLegDsLawAndWholeBodyFeedforwardDoNotAllocate) {
  const Trajectory traj = Trajectory::load(standing_walk_file());
  Rig r("B", [](DaemonConfig& c) {
    c.ds_law = "per_leg";
    c.ds_feedforward = "whole_body";
    c.switch_instant = "least_jump";   // the candidate evaluations use both terms too
    c.switch_on = "schedule";
    c.gain_blend = 0.05;               // and the blended DS gains (walk.gain_blend)
  });
  ASSERT_FALSE(r.loop->cop_layer().on());
  EXPECT_TRUE(r.loop->ds_per_leg());
  EXPECT_TRUE(r.loop->ds_whole_body());
  EXPECT_EQ(walk_allocations(r, traj), 0);
  EXPECT_EQ(r.loop->switch_count(), 2);
}

// walk.ds_feedforward whole_body: the load share moves from half on each foot (standing) to
// the next support foot by t_d - early_window, is that foot's in single support, starts the
// next DS on it and settles to half when no switch follows; the DS -> LSS switch's
// feed-forward part is then zero, where the paper's DS law's steps from the half split to the
// whole load.
TEST(DaemonLoop, WholeBodyFeedforwardMovesTheLoadOverTheDoubleSupportAndShrinksTheSwitchJump) {
  Vec6 crouch;   // knees bent: gravity loads the joints (straight legs carry it on the axes)
  crouch << -0.25, 0.5, -0.25, -0.25, 0.5, -0.25;
  const Trajectory traj = Trajectory::load(standing_walk_file(0.0, crouch, "walk_crouch.csv"));   // DS, LSS 0.3-0.6 s, DS
  auto first_switch = [&](const char* ds_ff, double& share_mid, double& share_before, Phase& phase_before) {
    Rig r("A", [&](DaemonConfig& c) {
      c.ds_feedforward = ds_ff;
      c.switch_on = "schedule";
    });
    sim::InitialState s0;
    s0.q = crouch;
    r.backend->plant_->reset(s0);
    r.loop->set_trajectory(&traj);
    r.run(0.05);
    EXPECT_EQ(r.loop->ds_right_share(), 0.5);   // standing: half on each foot
    r.loop->set_mode_local(Mode::Walk, r.now);
    r.run(0.125);
    share_mid = r.loop->ds_right_share();
    r.run(0.15);   // 0.275 s: past t_d - early_window = 0.25 s, before t_d
    share_before = r.loop->ds_right_share();
    phase_before = r.loop->phase();
    r.run(0.05);   // the switch to LSS at 0.3 s
    EXPECT_EQ(r.loop->phase(), Phase::LSS);
    EXPECT_EQ(r.loop->ds_right_share(), 0.0);
    const SwitchJumpTerms t = r.loop->last_switch_terms();
    r.run(0.31);   // back in DS at 0.6 s
    EXPECT_EQ(r.loop->phase(), Phase::DS);
    EXPECT_LT(r.loop->ds_right_share(), 0.01);   // the load starts on the foot it was on
    r.run(0.6);    // no switch follows: half on each foot 0.5 s after the entry
    EXPECT_DOUBLE_EQ(r.loop->ds_right_share(), 0.5);
    return t;
  };
  double mid = 0.0, before = 0.0;
  Phase ph = Phase::LSS;
  const SwitchJumpTerms wb = first_switch("whole_body", mid, before, ph);
  EXPECT_GT(mid, 0.0);
  EXPECT_LT(mid, 0.5);
  EXPECT_EQ(before, 0.0);
  EXPECT_EQ(ph, Phase::DS);
  const SwitchJumpTerms paper = first_switch("paper", mid, before, ph);
  EXPECT_EQ(paper.ds_feedforward.norm(), 0.0);
  EXPECT_GT(wb.ds_feedforward.cwiseAbs().maxCoeff(), 0.5);
  // The split (switch_jump.hpp) on each side's inputs as the option leaves them: the
  // feed-forward part is the paper's 1.2 V equal-split step, and with the whole-body load
  // share (0 on the right foot, the LSS model's) nothing; what is left is the gains part.
  EXPECT_GT(paper.feedforward.cwiseAbs().maxCoeff(), 1.0);
  EXPECT_LT(wb.feedforward.cwiseAbs().maxCoeff(), 1e-9);
  EXPECT_LT((wb.total - wb.gains - wb.averaging).cwiseAbs().maxCoeff(), 1e-9);
  EXPECT_LT(wb.total.cwiseAbs().maxCoeff(), paper.total.cwiseAbs().maxCoeff());
}

// walk.gain_blend (gain_blend.hpp): the DS law's gains move to the next support's over W
// before t_d - early_window and start the next DS on the last support's, so the gains part
// of the switch jump, (K_to - K_from) e, is zero at both switches of a step, where without
// the blend it is what the two DS options leave.
TEST(DaemonLoop, GainBlendTakesTheGainPartOutOfBothSwitchesOfAStep) {
  Vec6 crouch;
  crouch << -0.25, 0.5, -0.25, -0.25, 0.5, -0.25;
  const Trajectory traj = Trajectory::load(standing_walk_file(0.0, crouch, "walk_crouch.csv"));   // DS, LSS 0.3-0.6 s, DS
  struct Seen {
    SwitchJumpTerms to_ss, to_ds;
    GainBlendWeights mid, ramp, held, entry;
  };
  auto step = [&](double blend) {
    Rig r("A", [&](DaemonConfig& c) {
      c.ds_law = "per_leg";
      c.ds_feedforward = "whole_body";
      c.switch_on = "schedule";
      c.bumpless_transfer = false;
      c.gain_blend = blend;
    });
    sim::InitialState s0;
    s0.q = crouch;
    r.backend->plant_->reset(s0);
    r.loop->set_trajectory(&traj);
    r.run(0.05);
    r.loop->set_mode_local(Mode::Walk, r.now);
    Seen o;
    r.run(0.1);       // 0.1 s: the first DS, K_DS (the load's move ends at 0.25 s)
    o.mid = r.loop->gain_blend_weights_now();
    r.run(0.125);     // 0.225 s: half way from K_DS to K_LSS over 0.2-0.25 s
    o.ramp = r.loop->gain_blend_weights_now();
    r.run(0.05);      // 0.275 s: held at K_LSS until the switch at t_d = 0.3 s
    o.held = r.loop->gain_blend_weights_now();
    r.run(0.05);
    EXPECT_EQ(r.loop->phase(), Phase::LSS);
    o.to_ss = r.loop->last_switch_terms();
    r.run(0.28);      // back in DS at 0.6 s, 5 ms in
    EXPECT_EQ(r.loop->phase(), Phase::DS);
    o.entry = r.loop->gain_blend_weights_now();
    o.to_ds = r.loop->last_switch_terms();
    return o;
  };
  const Seen on = step(0.05), off = step(0.0);
  EXPECT_EQ(on.mid.prev + on.mid.next, 0.0);
  EXPECT_NEAR(on.ramp.next, 0.5, 0.05);
  EXPECT_EQ(on.ramp.prev, 0.0);
  EXPECT_EQ(on.held.next, 1.0);
  EXPECT_GT(on.entry.prev, 0.5);   // the DS just entered runs (close to) LSS's gains
  EXPECT_EQ(off.ramp.next + off.held.next + off.entry.prev, 0.0);
  EXPECT_LT(on.to_ss.gains.cwiseAbs().maxCoeff(), 1e-9);
  EXPECT_LT(on.to_ds.gains.cwiseAbs().maxCoeff(), 1e-9);
  EXPECT_GT(off.to_ss.gains.cwiseAbs().maxCoeff(), 1e-3);
  EXPECT_LT(on.to_ss.total.cwiseAbs().maxCoeff(), off.to_ss.total.cwiseAbs().maxCoeff());
}

// The same with the CoP / ZMP feedback layer on (its CoP estimate, DCM, offsets, the per-leg
// DS term), walking and then balancing: still nothing allocated, and the layer did act.
TEST(DaemonLoop, CopFeedbackLayerDoesNotAllocate) {
  const Trajectory traj = Trajectory::load(standing_walk_file(0.02));
  Rig r("B", [](DaemonConfig& c) {
    c.cop_feedback = "on";
    c.switch_on = "schedule";   // the reduced plant: no contacts to sense
  });
  ASSERT_TRUE(r.loop->cop_layer().on());
  r.loop->set_trajectory(&traj);
  r.run(0.05);
  long n = 0;
  double lean_walk = 0.0, lean_balance = 0.0, swing_walk = 0.0, split_walk = 0.0;
  {
    coman::test::AllocCounter c;
    r.loop->set_mode_local(Mode::Walk, r.now);
    for (int k = 0; k < 12; ++k) {
      r.run_as_the_runner(100);
      lean_walk = std::max(lean_walk, std::abs(r.loop->cop_layer().state().lean));
      swing_walk = std::max(swing_walk, r.loop->cop_layer().swing_foot_offsets().cwiseAbs().maxCoeff());
      // This walk's first single-support tick has a straight swing leg: J singular, offsets held.
      ASSERT_TRUE(r.loop->cop_layer().swing_foot_offsets().allFinite()) << "k " << k;
      split_walk = std::max(split_walk, std::abs(r.loop->cop_layer().load_split_dz()));
    }
    Vec6 sp;
    sp << -0.1, 0.2, -0.1, -0.1, 0.2, -0.1;   // the CoM ahead of the ankles: not the desired CoP
    r.loop->set_balance_setpoint(sp);
    r.loop->set_mode_local(Mode::Balance, r.now);
    r.run_as_the_runner(1000);
    lean_balance = std::abs(r.loop->cop_layer().state().lean);
    n = c.count();
  }
  EXPECT_EQ(n, 0);
  EXPECT_EQ(r.loop->switch_count(), 2);   // DS -> LSS -> DS
  EXPECT_GT(lean_walk, 0.0);
  EXPECT_GT(swing_walk, 0.0);             // single support: the swing foot's pose acted
  EXPECT_GT(split_walk, 0.0);             // double support: the load split acted (straight legs: its
                                          // directions are near zero, the walk unchanged)
  EXPECT_GT(lean_balance, 0.0);           // standing CoP 0: the legs lean to put it there
}

// Balance with the recovery step (cop_feedback.recovery_step): a setpoint leaning forward puts
// the capture point past the trigger, the loop plans the step, switches to LSS, swings and
// lands back in DS (forced at the swing's end on the bolted reduced plant): nothing allocated.
TEST(DaemonLoop, RecoveryStepDoesNotAllocate) {
  Rig r("A", [](DaemonConfig& c) {
    c.cop_feedback = "on";
    c.recovery_step.enabled = true;
    c.recovery_step.trigger_margin = -0.05;   // a capture point 40 mm ahead of the ankles steps
    c.cop_gains.max_lean = 0.0;               // the layer does not lean the setpoint back
  });
  r.loop->set_mode_local(Mode::Hold, 0);
  r.run(0.05);
  Vec6 sp;
  sp << -0.2, 0.0, 0.2, 0.2, 0.0, -0.2;   // leaning forward about the ankles: the CoM ~70 mm ahead
  r.loop->set_balance_setpoint(sp);
  long n = 0;
  {
    coman::test::AllocCounter c;
    r.loop->set_mode_local(Mode::Balance, r.now);
    r.run_as_the_runner(1500);   // the step, the settling and the landed stance after it
    n = c.count();
  }
  EXPECT_EQ(n, 0);
  EXPECT_EQ(r.loop->recovery_steps(), 1);
  EXPECT_EQ(r.loop->switch_count(), 2);   // DS -> LSS -> DS
  EXPECT_FALSE(r.loop->stepping());
  EXPECT_EQ(r.loop->phase(), Phase::DS);
}

// After a recovery step and its settling the landed stance stands on the joint references
// alone (cop_feedback.step_stance_layer false, the stock file's): the reference is the
// landed posture, to the bit after the settling's last tick, the layer's offsets zero, also
// after balance is left and entered again (until a new set-point).  With the key true
// the layer is back: its offsets move the reference off that posture (docs/daemon.md,
// "Recovery step", 4).
TEST(DaemonLoop, TheLandedStanceStandsOnTheJointReferences) {
  for (const bool layer : {false, true}) {
    Rig r("A", [&](DaemonConfig& c) {
      c.cop_feedback = "on";
      c.recovery_step.enabled = true;
      c.recovery_step.trigger_margin = -0.05;   // as RecoveryStepDoesNotAllocate's
      c.recovery_step.stance_layer = layer;
    });
    EXPECT_EQ(r.cfg.recovery_step.stance_layer, layer);
    r.loop->set_mode_local(Mode::Hold, 0);
    r.run(0.05);
    Vec6 sp;
    sp << -0.35, 0.0, 0.35, 0.35, 0.0, -0.35;   // the CoM beyond the toe, beyond what the lean takes back
    r.loop->set_balance_setpoint(sp);
    r.loop->set_mode_local(Mode::Balance, r.now);
    int at_landed = 0, after = 0;
    double off = 0.0;
    for (int i = 0; i < 3000; ++i) {
      r.loop->tick(r.now);
      r.now += 1000;
      TickRecord t;
      while (r.q->ticks.pop(t)) {
        if (r.loop->recovery_steps() == 1 && !r.loop->stepping() && !r.loop->settling()) {
          ++after;
          at_landed += t.q_d == r.loop->recovery_step().landed();
          off = std::max(off, (t.q_d - r.loop->recovery_step().landed()).cwiseAbs().maxCoeff());
        }
      }
      StatusRecord st;
      while (r.q->status.pop(st)) {
      }
    }
    ASSERT_EQ(r.loop->recovery_steps(), 1) << "layer " << layer;
    ASSERT_GT(after, 700);
    if (!layer) {
      // All but the settling's last tick (its blend's rounding, 1e-16) to the bit.
      EXPECT_GE(at_landed, after - 1);
      EXPECT_LT(off, 1e-12);
    } else {
      EXPECT_GT(off, 1e-4) << "the layer back did not act";
    }
    std::printf("step_stance_layer %s: %d of %d ticks at the landed posture, largest offset %.3g rad\n",
                layer ? "true" : "false", at_landed, after, off);
    if (layer) continue;
    // Leaving balance and entering it again keeps the landed stance: no layer, no second
    // step planned from the feet apart.
    const Vec6 landed = r.loop->recovery_step().landed();
    r.loop->set_mode_local(Mode::Hold, r.now);
    r.run(0.2);
    r.loop->set_mode_local(Mode::Balance, r.now);
    double again = 0.0;
    for (int i = 0; i < 1000; ++i) {
      r.loop->tick(r.now);
      r.now += 1000;
      TickRecord t;
      while (r.q->ticks.pop(t)) again = std::max(again, (t.q_d - landed).cwiseAbs().maxCoeff());
      StatusRecord st;
      while (r.q->status.pop(st)) {
      }
    }
    EXPECT_EQ(again, 0.0);
    EXPECT_EQ(r.loop->recovery_steps(), 1);
    // A new set-point (the forward lean again) ends it: the trigger is armed again and steps.
    r.loop->set_balance_setpoint(sp);
    r.run(0.5);
    EXPECT_EQ(r.loop->recovery_steps(), 2);
  }
}

// The loop's timing histogram: percentiles over one status interval, and a clear() that
// zeroes just the used bins leaves nothing behind for the next interval.
TEST(LoopStats, HistogramQuantilesSurviveClear) {
  auto h = std::make_unique<Histogram>();
  for (int i = 1; i <= 100; ++i) h->add(1000.0 + i);   // 1001..1100 us
  EXPECT_EQ(h->count(), 100);
  EXPECT_DOUBLE_EQ(h->quantile(0.5), 1051.0);   // upper edge of the 50th sample's bin
  EXPECT_DOUBLE_EQ(h->quantile(0.99), 1100.0);
  EXPECT_DOUBLE_EQ(h->max(), 1100.0);
  h->clear();
  EXPECT_EQ(h->quantile(0.5), 0.0);
  for (int i = 0; i < 10; ++i) h->add(20.5);   // a new interval, far from the old bins
  h->add(50000.0);                             // overflow bin
  EXPECT_DOUBLE_EQ(h->quantile(0.5), 21.0);
  EXPECT_DOUBLE_EQ(h->quantile(0.9), 21.0);
  EXPECT_DOUBLE_EQ(h->quantile(1.0), 20001.0);   // the overflow bin's edge (below max)
  h->clear();
  h->add(1050.0);                              // a bin the first interval had used
  EXPECT_DOUBLE_EQ(h->quantile(0.5), 1050.0);
  EXPECT_EQ(h->count(), 1);
}
