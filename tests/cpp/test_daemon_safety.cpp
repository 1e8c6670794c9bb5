// The safety layer of the daemon's loop: the fault -> mode table (every (mode, fault)
// pair, in the pure policy and in the running loop), exact safe outputs with nothing added,
// bounded shutdown in every state, the faults that stop the robot (joint past its limit,
// velocity jump, foot wrench out of range, diverged plant), every robot frame checked, and
// the configured gain bounds.
#include <gtest/gtest.h>

#include <cmath>

#include "coman/hal/robot_backend.hpp"
#include "daemon_rig.hpp"
#include "gain_bounds.hpp"
#include "safety_policy.hpp"

using namespace coman;
using namespace coman::daemon;
using coman::test::Rig;

namespace {

constexpr Mode kModes[] = {Mode::Idle, Mode::Hold, Mode::Balance, Mode::Walk,
                           Mode::Safe, Mode::Estop, Mode::Damp};

// What docs/daemon.md's table says each fault forces, written out independently of
// safety_policy.hpp so that a change to either shows here.
Mode expected_mode(Mode m, Fault f) {
  if (m == Mode::Estop || f == kFaultEstop) return Mode::Estop;
  if (m == Mode::Safe) return Mode::Safe;
  switch (f) {
    case kFaultJointLimit:
    case kFaultWatchdog:
    case kFaultSwitchCondition: return m;
    default: return Mode::Safe;
  }
}

}  // namespace

TEST(SafetyPolicy, EveryModeAndFaultPair) {
  for (Mode m : kModes) {
    EXPECT_EQ(mode_under_faults(m, 0), m) << mode_name(m);
    for (Fault f : kAllFaults) EXPECT_EQ(mode_under_faults(m, f), expected_mode(m, f)) << mode_name(m) << " fault " << f;
  }
  // Several faults at once: the strongest reaction wins.
  EXPECT_EQ(mode_under_faults(Mode::Walk, kFaultEstop | kFaultSensorStale), Mode::Estop);
  EXPECT_EQ(mode_under_faults(Mode::Walk, kFaultWatchdog | kFaultJointBeyondLimit), Mode::Safe);
  // An unnamed bit is treated as a fault that stops the robot.
  EXPECT_EQ(mode_under_faults(Mode::Walk, 1 << 20), Mode::Safe);
}

TEST(SafetyPolicy, OutputRules) {
  EXPECT_EQ(output_rule(Mode::Hold, false), OutputRule::Controlled);
  EXPECT_EQ(output_rule(Mode::Balance, false), OutputRule::Controlled);
  EXPECT_EQ(output_rule(Mode::Walk, false), OutputRule::Controlled);
  EXPECT_EQ(output_rule(Mode::Idle, false), OutputRule::RampToZero);
  for (Mode m : {Mode::Safe, Mode::Damp, Mode::Estop}) EXPECT_EQ(output_rule(m, false), OutputRule::SafeOutput);
  for (Mode m : kModes)
    EXPECT_EQ(output_rule(m, true), m == Mode::Estop ? OutputRule::SafeOutput : OutputRule::RampToZero);
}

namespace {

// Puts the loop in mode m on a standing robot (walk: a streamed reference, the stance).
void enter_mode(Rig& r, Mode m) {
  r.loop->set_mode_local(Mode::Hold, 0);
  r.run(0.3);
  if (m == Mode::Hold) return;
  if (m == Mode::Safe) {
    r.backend->fatal = nullptr;
    r.send(r.op(kCmdSetMode, Mode::Safe));
  } else if (m == Mode::Estop) {
    r.send(r.op(kCmdEstop));
  } else {
    r.send(r.op(kCmdSetMode, m));
  }
  r.run(0.05);
  ASSERT_EQ(r.loop->mode(), m);
}

// Injects fault f through the backend or the inbox.  False for faults the loop raises
// only in walking or never from one frame (tested elsewhere).
bool inject(Rig& r, Fault f) {
  switch (f) {
    case daemon::kFaultSensorNonFinite: r.backend->nan_ = true; return true;
    case kFaultSensorStale: r.backend->freeze_seq_ = true; r.run(r.cfg.sensor_timeout + 0.003); return true;
    case kFaultJointBeyondLimit:
      r.backend->q_override_drive = kLK;
      r.backend->q_override = 2.3;   // the knee's URDF limit is 1.92 rad
      return true;
    case kFaultSensorJump:
      r.backend->qdot_override_drive = kLH;
      r.backend->qdot_override = 10.0;   // from ~0 in one tick
      return true;
    case kFaultFtRange: r.backend->ft_override = 1e12; return true;
    case kFaultEstop: r.send(r.op(kCmdEstop)); return true;
    case kFaultHalWrite: r.backend->write_fails = true; return true;
    case kFaultPlant: r.backend->fatal = "test: plant diverged"; return true;
    case kFaultFall: r.backend->fall = "test: fell"; return true;
    case kFaultDriver: r.backend->driver_faults = hal::kDriverJointNames; return true;
    default: return false;
  }
}

}  // namespace

// The running loop agrees with the table: after one tick with the fault the mode is the
// table's, the fault bit is set, and in safe / e-stop the command is exactly the safe
// output (0 V with the default safe_damping of 0) from that very tick on.
TEST(SafetyPolicy, TheLoopFollowsTheTableForEveryModeAndInjectableFault) {
  int checked = 0;
  for (Mode m : kModes) {
    for (Fault f : kAllFaults) {
      Rig r("A");
      enter_mode(r, m);
      if (!inject(r, f)) continue;
      r.run(0.001);
      const Mode want = expected_mode(m, f);
      EXPECT_EQ(r.loop->mode(), want) << mode_name(m) << " + fault " << f << " -> " << mode_name(r.loop->mode());
      EXPECT_TRUE(r.loop->faults() & f) << mode_name(m) << " fault " << f;
      if (want == Mode::Safe || want == Mode::Estop) {
        // (A refused write is known only after the command was sent: 0 V from the next tick.)
        if (f != kFaultHalWrite) {
          EXPECT_EQ(r.loop->last_volts().cwiseAbs().maxCoeff(), 0.0) << mode_name(m) << " fault " << f;
        }
        r.run(0.001);
        r.reset_extremes();
        r.run(0.05);
        EXPECT_EQ(r.max_abs_since_reset(), 0.0) << mode_name(m) << " fault " << f;
      }
      ++checked;
    }
  }
  EXPECT_EQ(checked, 7 * 10);
}

// Issue 10, item 2: a joint reading past the soft-stop margin made safe mode, e-stop and
// shutdown drive the limit spring (up to 24 V), and SIGTERM never completed.
TEST(SafetyPolicy, NothingAddsVoltageInSafeEstopOrShutdown) {
  for (Mode m : {Mode::Safe, Mode::Estop}) {
    Rig r("A");
    enter_mode(r, m);
    // The knee reads inside its limit but past the soft-stop margin (no joint fault).
    r.backend->q_override_drive = kLK;
    r.backend->q_override = r.models->lss.rigid.upper[kLK] - 0.5 * r.cfg.soft_stop_margin;
    r.reset_extremes();
    r.run(0.2);
    EXPECT_EQ(r.max_abs_since_reset(), 0.0) << mode_name(m);
    // Shutdown from there ends at once (already at 0 V).
    r.loop->request_shutdown();
    r.run(0.001);
    EXPECT_TRUE(r.loop->finished()) << mode_name(m);
  }
}

TEST(SafetyPolicy, ShutdownRampsDownWithinABoundInEveryControlledMode) {
  for (Mode m : {Mode::Hold, Mode::Balance, Mode::Idle, Mode::Damp}) {
    Rig r("A");
    enter_mode(r, m);
    // A large command in flight, and the knee in the soft-stop zone pushing back.
    Vec6 sp;
    sp << 0.15, 0.4, -0.25, -0.25, 0.4, 0.15;
    r.loop->set_balance_setpoint(sp);
    r.backend->q_override_drive = kRK;
    r.backend->q_override = r.models->lss.rigid.lower[kRK] + 0.5 * r.cfg.soft_stop_margin;
    r.run(0.1);
    r.loop->request_shutdown();
    const int bound = static_cast<int>(std::ceil(r.cfg.voltage / r.cfg.slew_v_per_tick)) + 1;
    Vec6 prev = r.loop->last_volts();
    int ticks = 0;
    while (!r.loop->finished() && ticks < 10 * bound) {
      r.run(0.001);
      ++ticks;
      const Vec6& v = r.loop->last_volts();
      for (int i = 0; i < kNumDrives; ++i) EXPECT_LE(std::abs(v[i]), std::abs(prev[i]) + 1e-12) << mode_name(m);
      prev = v;
    }
    EXPECT_TRUE(r.loop->finished()) << mode_name(m);
    EXPECT_LE(ticks, bound) << mode_name(m);
  }
}

// Issue 10, item 3: LK = 2.3 rad (limit 1.92) left the daemon balancing with 24 V against
// the reading; a 0.5 -> 10 rad/s jump and FT readings of 1e12 N gave no reaction.
TEST(SafetyPolicy, FaultsThatStopTheRobot) {
  {
    Rig r("A");
    enter_mode(r, Mode::Balance);
    r.backend->q_override_drive = kLK;
    r.backend->q_override = 2.3;
    r.run(0.001);
    EXPECT_EQ(r.loop->mode(), Mode::Safe);
    EXPECT_TRUE(r.loop->faults() & kFaultJointBeyondLimit);
    EXPECT_EQ(r.loop->last_volts().cwiseAbs().maxCoeff(), 0.0);
  }
  {
    // Within the tolerance past the limit: the soft stop acts, control goes on.  (The reading
    // is put there in one tick, which the velocity cross-check would call a jump: off here.)
    Rig r("A", [](DaemonConfig& c) { c.max_velocity_mismatch = 0.0; c.max_link_acceleration = 0.0; });
    enter_mode(r, Mode::Balance);
    r.backend->q_override_drive = kLK;
    r.backend->q_override = r.models->lss.rigid.upper[kLK] + 0.5 * r.cfg.joint_limit_tolerance;
    r.run(0.01);
    EXPECT_EQ(r.loop->mode(), Mode::Balance);
    EXPECT_TRUE(r.loop->faults() & kFaultJointLimit);
  }
  {
    Rig r("A");
    enter_mode(r, Mode::Hold);
    r.backend->qdot_override_drive = kLH;
    r.backend->qdot_override = 0.5;
    r.run(0.01);
    EXPECT_EQ(r.loop->mode(), Mode::Hold);   // a steady reading is not a jump
    r.backend->qdot_override = 10.0;
    r.run(0.001);
    EXPECT_EQ(r.loop->mode(), Mode::Safe);
    EXPECT_TRUE(r.loop->faults() & kFaultSensorJump);
  }
  {
    Rig r("A");
    enter_mode(r, Mode::Hold);
    r.backend->ft_override = 1e12;
    r.run(0.001);
    EXPECT_EQ(r.loop->mode(), Mode::Safe);
    EXPECT_TRUE(r.loop->faults() & kFaultFtRange);
  }
}

// Issue 10, item 9: a diverged plant is a fault that ends the run.
TEST(SafetyPolicy, ABackendThatCannotGoOnEndsTheRun) {
  Rig r("A");
  enter_mode(r, Mode::Hold);
  r.backend->fatal = "test: plant diverged";
  r.run(0.001);
  EXPECT_EQ(r.loop->mode(), Mode::Safe);
  EXPECT_TRUE(r.loop->faults() & kFaultPlant);
  ASSERT_NE(r.loop->fatal_error(), nullptr);
  EXPECT_STREQ(r.loop->fatal_error(), "test: plant diverged");
}

// Issue 11: a fall of the simulated robot is a result the log must show.  The sim backend
// reports the plant's own fall (its truth: the upper body past the fall bounds); the loop
// latches FAULT_FALL on the first tick after it, and goes safe.
TEST(SafetyPolicy, ASimulatedFallIsLatchedOnTheNextTick) {
  DaemonConfig cfg = load_daemon_config(coman::test::source_path("config/daemon.yaml"));
  auto models = coman::test::stock_models();
  sim::PlantOptions po;
  auto plant = sim::make_plant("contact", models, po);
  sim::InitialState s0;
  s0.q << -0.3, 0.3, -0.3, -0.3, 0.3, -0.3;   // Fig. 2's step posture: tips forward unpowered
  plant->reset(s0);
  auto b = std::make_unique<hal::SimBackend>(std::move(plant));
  hal::SimBackend* sb = b.get();
  hal::Hal hal(std::move(b), hal_limits(cfg));
  Queues q;
  ControlLoop loop(cfg, models, load_gains(coman::test::source_path("config/gains.yaml")), hal, q);
  loop.set_mode_local(Mode::Idle, 0);   // 0 V: the robot folds and falls
  std::int64_t now = 0, latched_at = -1;
  TickRecord t;
  StatusRecord st;
  for (int i = 0; i < 3000 && latched_at < 0; ++i, now += 1000) {
    loop.tick(now);
    if (loop.faults() & kFaultFall) latched_at = now;
    while (q.ticks.pop(t)) {
    }
    while (q.status.pop(st)) {
    }
  }
  ASSERT_GE(latched_at, 0) << "the unpowered robot did not fall in 3 s";
  const sim::PlantTruth& truth = sb->plant().truth();
  ASSERT_TRUE(truth.fallen);
  EXPECT_NE(hal.fallen(), nullptr);
  // The plant fell in the step the tick before sent; this tick read it.
  EXPECT_NEAR(1e-6 * static_cast<double>(latched_at), truth.fall_time, 1e-9);
  EXPECT_EQ(loop.mode(), Mode::Safe);
  EXPECT_EQ(loop.fatal_error(), nullptr);   // a fall is a result, not a diverged plant
}

// Issue 10, item 4: the robot HAL kept only the latest frame, so a NaN or out-of-range
// frame followed by a good one within a tick was never seen.
TEST(RobotHal, EveryFrameIsCheckedNotOnlyTheNewest) {
  struct Case {
    const char* what;
    void (*spoil)(SensorFrame&);
    std::uint8_t bit;
  };
  const Case cases[] = {
      {"NaN", [](SensorFrame& f) { f.q[1] = std::nan(""); }, hal::kReadNonFinite},
      {"angle out of range", [](SensorFrame& f) { f.q[1] = 5.0; }, hal::kReadOutOfRange},
      {"FT out of range", [](SensorFrame& f) { f.ft_right[2] = 1e12; }, hal::kReadFtOutOfRange},
  };
  for (const Case& c : cases) {
    hal::SensorMailbox mailbox;
    hal::CommandQueue commands;
    hal::HalLimits lim;
    hal::Hal h(std::make_unique<hal::RobotBackend>(mailbox, commands), lim);
    SensorFrame f;
    f.ft_left[2] = f.ft_right[2] = 84.8;
    f.seq = 1;
    f.utime = 1000;
    mailbox.write(f);
    SensorFrame out;
    EXPECT_EQ(h.read(out, 1000) & hal::kReadBad, 0) << c.what;
    SensorFrame bad = f;
    bad.seq = 2;
    bad.utime = 2000;
    c.spoil(bad);
    SensorFrame good = f;
    good.seq = 3;
    good.utime = 3000;
    mailbox.write(bad);
    mailbox.write(good);
    const std::uint8_t st = h.read(out, 3000);
    EXPECT_EQ(out.seq, 3) << c.what;          // the newest frame is the one used ...
    EXPECT_TRUE(st & c.bit) << c.what;        // ... and the bad one before it was seen
    EXPECT_EQ(h.counters().frames_checked, 3) << c.what;
  }
}

// Issue 10, item 5: gains of 1e6 were accepted over LCM.
TEST(GainBounds, OutOfBoundsGainsAreRefusedWithTheirName) {
  DaemonConfig cfg = load_daemon_config(coman::test::source_path("config/daemon.yaml"));
  const GainSet gains = load_gains(coman::test::source_path("config/gains.yaml"));
  EXPECT_EQ(check_gain_bounds(gains, cfg), "");   // the shipped gains are inside
  PhaseGains g = gains.get(Phase::RSS, ControllerType::B);
  g.K_m1[2] = 1e6;
  const std::string why = check_gain_bounds(g, cfg);
  EXPECT_NE(why.find("K_m1[2]"), std::string::npos) << why;
  EXPECT_NE(why.find("gain_bounds.K_m1"), std::string::npos) << why;
  g = gains.get(Phase::DS, ControllerType::A);
  g.K_j2[0] = -1e6;
  EXPECT_NE(check_gain_bounds(g, cfg).find("K_j2[0]"), std::string::npos);
  GainSet bad = gains;
  bad.get(Phase::LSS, ControllerType::C).K_m2[5] = 1e3;
  EXPECT_EQ(check_gain_bounds(bad, cfg).rfind("LSS.C: K_m2[5]", 0), 0u) << check_gain_bounds(bad, cfg);
}
