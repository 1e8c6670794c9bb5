// The LCM robot bridge (cpp/daemon/lcm_robot_bridge.hpp) and the HAL's lifecycle: the robot
// protocol fed as datagrams through the I/O thread's on_message, read through the Hal as
// the loop reads it.
//  - both halves of a sample are paired by seq (the FT frame's seq used to be stored and
//    never read: a joint state and the FT of another sample made one frame);
//  - joint names in the drive order, seq going backwards: named driver faults, the loop safe;
//  - the calibration values applied once, in the bridge;
//  - lockstep: a repeated frame is answered with the same command again;
//  - the lifecycle: nothing delivered before activate, a bad calibration refused at configure.
#include <gtest/gtest.h>

#include <lcm/lcm-cpp.hpp>
#include <vector>

#include "coman/force_torque_t.hpp"
#include "coman/joint_state_t.hpp"
#include "control_loop.hpp"
#include "daemon_config.hpp"
#include "hal_limits.hpp"
#include "inbound_fuzz.hpp"
#include "io_thread.hpp"
#include "test_support.hpp"

using namespace coman;
using namespace coman::daemon;

namespace {

// A robot bridge behind its Hal (manual lifecycle) and an I/O thread that is not started.
struct BridgeRig {
  DaemonConfig cfg;
  LcmRobotBridge* bridge = nullptr;
  std::unique_ptr<hal::Hal> hal;
  std::unique_ptr<Queues> q = std::make_unique<Queues>();
  std::unique_ptr<IoThread> io;
  std::int64_t now = 0;

  explicit BridgeRig(const std::function<void(DaemonConfig&)>& tweak = {}, bool activate = true) {
    cfg = load_daemon_config(coman::test::source_path("config/daemon.yaml"));
    cfg.hal = "robot";
    if (tweak) tweak(cfg);
    auto b = std::make_unique<LcmRobotBridge>(cfg);
    bridge = b.get();
    hal = std::make_unique<hal::Hal>(std::move(b), hal_limits(cfg), hal::Hal::Start::Manual);
    io = std::make_unique<IoThread>(cfg, coman::test::stock_models(), *q, bridge);
    if (activate) {
      EXPECT_TRUE(hal->configure()) << hal->error_text();
      EXPECT_TRUE(hal->activate()) << hal->error_text();
    }
  }
  void feed(const std::string& channel, fuzz::Bytes b) {
    lcm::ReceiveBuffer rb{};
    rb.data = b.data();
    rb.data_size = static_cast<std::uint32_t>(b.size());
    io->on_message(&rb, channel);
  }
  // tag: a value the frame checks do not judge (the torque reading), to tell samples apart.
  static joint_state_t state(std::int64_t seq, double tag = 0.0) {
    joint_state_t m{};
    m.utime = 1000 * seq;
    m.seq = seq;
    m.num_joints = 6;
    m.joint_name = {"LA", "LK", "LH", "RH", "RK", "RA"};
    m.q = m.qdot = m.theta = m.theta_dot = m.tau = std::vector<double>(6, 0.0);
    m.tau[1] = tag;
    return m;
  }
  static force_torque_t ft(std::int64_t seq, double fz) {
    force_torque_t m{};
    m.utime = 1000 * seq;
    m.seq = seq;
    m.left[2] = m.right[2] = fz;
    return m;
  }
  void send_state(const joint_state_t& m) { feed(cfg.channels.robot_sensors, fuzz::encode(m)); }
  void send_ft(const force_torque_t& m) { feed(cfg.channels.robot_ft, fuzz::encode(m)); }
  std::uint8_t read(SensorFrame& f) {
    now += 1000;
    return hal->read(f, now);
  }
};

}  // namespace

// Issue 14: the FT frame's seq was stored and never read, so a joint state and the FT of
// another sample made one frame.  Now a frame is the two halves of one seq.
TEST(RobotBridge, AFrameIsBothHalvesOfOneSeq) {
  BridgeRig r;
  SensorFrame f;
  r.send_state(BridgeRig::state(1, 0.1));
  EXPECT_TRUE(r.read(f) & hal::kReadNoData) << "half a sample is not a frame";
  r.send_ft(BridgeRig::ft(1, 80.0));
  EXPECT_EQ(r.read(f) & hal::kReadBad, 0);
  EXPECT_EQ(f.seq, 1);
  EXPECT_EQ(f.tau[1], 0.1);
  EXPECT_EQ(f.ft_left[2], 80.0);
  // The FT of sample 3 after the joint state of sample 2: no frame pairs them.
  r.send_state(BridgeRig::state(2, 0.2));
  r.send_ft(BridgeRig::ft(3, 90.0));
  r.read(f);
  EXPECT_EQ(f.seq, 1) << "a joint state and another sample's FT were combined";
  // Sample 3 completes; sample 2's lone half is counted as unmatched and the loop sees the gap.
  r.send_state(BridgeRig::state(3, 0.3));
  const std::uint8_t st = r.read(f);
  EXPECT_EQ(f.seq, 3);
  EXPECT_EQ(f.tau[1], 0.3);
  EXPECT_EQ(f.ft_left[2], 90.0);
  EXPECT_TRUE(st & hal::kReadSeqGap);
  EXPECT_EQ(r.hal->driver_counters().unmatched, 1);
  EXPECT_EQ(r.hal->driver_counters().samples, 2);
  // Either half may come first (the timing bench publishes FT first).
  r.send_ft(BridgeRig::ft(4, 70.0));
  r.send_state(BridgeRig::state(4, 0.4));
  EXPECT_EQ(r.read(f) & hal::kReadBad, 0);
  EXPECT_EQ(f.seq, 4);
  EXPECT_EQ(f.ft_right[2], 70.0);
  EXPECT_EQ(r.hal->driver_faults(), 0u);
}

TEST(RobotBridge, WrongJointNamesAreANamedDriverFaultAndTheLoopGoesSafe) {
  BridgeRig r;
  auto models = coman::test::stock_models();
  ControlLoop loop(r.cfg, models, load_gains(coman::test::source_path("config/gains.yaml")), *r.hal, *r.q);
  loop.set_mode_local(Mode::Hold, 0);
  auto tick = [&] {
    r.now += 1000;
    loop.tick(r.now);
  };
  r.send_state(BridgeRig::state(1));
  r.send_ft(BridgeRig::ft(1, 84.8));
  tick();
  EXPECT_EQ(loop.mode(), Mode::Hold);
  joint_state_t swapped = BridgeRig::state(2);
  std::swap(swapped.joint_name[0], swapped.joint_name[5]);   // LA and RA wired the other way
  r.send_state(swapped);
  r.send_ft(BridgeRig::ft(2, 84.8));
  tick();
  EXPECT_EQ(loop.mode(), Mode::Safe);
  EXPECT_TRUE(loop.faults() & kFaultDriver);
  EXPECT_EQ(r.hal->driver_faults(), hal::kDriverJointNames);
  EXPECT_EQ(hal::driver_fault_names(r.hal->driver_faults()), "joint_names");
  EXPECT_EQ(r.hal->state(), hal::HalState::Error);
  EXPECT_EQ(r.hal->driver_counters().refused, 1);
  EXPECT_EQ(loop.last_volts().cwiseAbs().maxCoeff(), 0.0);
}

TEST(RobotBridge, ASeqGoingBackwardsIsRefusedAsADriverFault) {
  BridgeRig r;
  SensorFrame f;
  for (std::int64_t s : {5, 6}) {
    r.send_state(BridgeRig::state(s));
    r.send_ft(BridgeRig::ft(s, 84.8));
  }
  EXPECT_EQ(r.read(f) & hal::kReadBad, 0);
  r.send_state(BridgeRig::state(1));   // the robot restarted its counter
  r.send_ft(BridgeRig::ft(1, 84.8));
  const std::uint8_t st = r.read(f);
  EXPECT_TRUE(st & hal::kReadDriverFault);
  EXPECT_EQ(f.seq, 6);
  EXPECT_EQ(r.hal->driver_faults(), hal::kDriverSeqBackwards);
}

TEST(RobotBridge, CalibrationIsAppliedOnceInTheBridge) {
  BridgeRig r([](DaemonConfig& c) {
    c.calibration.link_offset << 0.01, -0.02, 0.03, -0.04, 0.05, -0.06;
    c.calibration.motor_offset << 0.1, 0.2, 0.3, -0.1, -0.2, -0.3;
    c.calibration.ft_bias_left << 1, 2, 3, 0.1, 0.2, 0.3;
    c.calibration.ft_bias_right << -1, -2, -3, -0.1, -0.2, -0.3;
  });
  joint_state_t raw = BridgeRig::state(1);
  for (int i = 0; i < 6; ++i) {
    raw.q[i] = 0.5 + r.cfg.calibration.link_offset[i];
    raw.theta[i] = 0.25 + r.cfg.calibration.motor_offset[i];
    raw.qdot[i] = 0.125;
  }
  force_torque_t ft = BridgeRig::ft(1, 0.0);
  for (int i = 0; i < 6; ++i) {
    ft.left[i] = 10.0 + r.cfg.calibration.ft_bias_left[i];
    ft.right[i] = 20.0 + r.cfg.calibration.ft_bias_right[i];
  }
  r.send_state(raw);
  r.send_ft(ft);
  SensorFrame f;
  ASSERT_EQ(r.read(f) & hal::kReadBad, 0);
  for (int i = 0; i < 6; ++i) {
    EXPECT_NEAR(f.q[i], 0.5, 1e-15) << i;
    EXPECT_NEAR(f.theta[i], 0.25, 1e-15) << i;
    EXPECT_EQ(f.qdot[i], 0.125) << "velocities carry no offset";
    EXPECT_NEAR(f.ft_left[i], 10.0, 1e-13) << i;
    EXPECT_NEAR(f.ft_right[i], 20.0, 1e-13) << i;
  }
  // Once: reading the same frame again does not subtract again.
  SensorFrame again;
  r.read(again);
  EXPECT_EQ(again.q, f.q);
}

TEST(RobotBridge, CalibrationValuesAreCheckedByName) {
  const std::string good = coman::test::source_path("config/daemon.yaml");
  DaemonConfig c = load_daemon_config(good);
  EXPECT_TRUE(c.calibration.is_zero());   // the shipped configuration: an uncalibrated robot
  c.calibration.motor_offset[4] = 2.0;    // more than a quarter turn: a sign or unit mistake
  try {
    validate(c);
    ADD_FAILURE() << "a 2 rad encoder offset was accepted";
  } catch (const std::exception& e) {
    EXPECT_NE(std::string(e.what()).find("robot_hal.calibration.motor_offset[4] (RK)"), std::string::npos) << e.what();
  }
  c.calibration.motor_offset[4] = 0.0;
  c.calibration.ft_bias_right[2] = std::nan("");
  EXPECT_THROW(validate(c), std::runtime_error);
  // The bridge refuses the same at configure (a driver built without the loader's check).
  DaemonConfig raw = load_daemon_config(good);
  raw.hal = "robot";
  raw.calibration.link_offset[0] = -3.0;
  hal::Hal h(std::make_unique<LcmRobotBridge>(raw), hal_limits(raw), hal::Hal::Start::Manual);
  EXPECT_FALSE(h.configure());
  EXPECT_EQ(h.state(), hal::HalState::Error);
  EXPECT_NE(std::string(h.error_text()).find("robot_hal.calibration.link_offset[0] (LA)"), std::string::npos)
      << h.error_text();
}

TEST(RobotBridge, LockstepAnswersARepeatedFrameWithTheSameCommandAgain) {
  BridgeRig r([](DaemonConfig& c) { c.lockstep = true; });
  SensorFrame f;
  r.send_state(BridgeRig::state(1));
  r.send_ft(BridgeRig::ft(1, 84.8));
  ASSERT_EQ(r.read(f) & hal::kReadBad, 0);
  Vec6 v;
  v << 1, 2, 3, 4, 5, 6;
  ASSERT_TRUE(r.hal->write(v));
  hal::RobotCommand c;
  ASSERT_TRUE(r.bridge->pop_command(c));
  EXPECT_EQ(c.sensor_seq, 1);
  EXPECT_FALSE(r.bridge->pop_command(c));
  // The command was lost: the robot sends frame 1 again; it is not a new frame for the
  // loop, and the same command goes out again.
  r.send_state(BridgeRig::state(1));
  r.send_ft(BridgeRig::ft(1, 84.8));
  ASSERT_TRUE(r.bridge->pop_command(c));
  EXPECT_EQ(c.sensor_seq, 1);
  EXPECT_EQ(c.seq, 1);
  EXPECT_EQ(c.volts, v);
  EXPECT_FALSE(r.bridge->pop_command(c));
  EXPECT_FALSE(r.hal->wait_for_frame(0)) << "a repeated frame must not start a tick";
  EXPECT_EQ(r.hal->driver_counters().duplicates, 2);
  EXPECT_EQ(r.hal->driver_counters().resent, 1);   // once per repeated sample
  EXPECT_EQ(r.hal->driver_counters().samples, 1);
}

TEST(HalLifecycle, NothingIsTakenOrSentOutsideTheActiveState) {
  BridgeRig r({}, /*activate=*/false);
  EXPECT_EQ(r.hal->state(), hal::HalState::Unconfigured);
  SensorFrame f;
  r.send_state(BridgeRig::state(1));
  r.send_ft(BridgeRig::ft(1, 84.8));
  EXPECT_EQ(r.bridge->counters().samples, 0) << "a frame was taken before activate";
  ASSERT_TRUE(r.hal->configure());
  EXPECT_EQ(r.hal->state(), hal::HalState::Inactive);
  ASSERT_TRUE(r.hal->activate());
  EXPECT_EQ(r.hal->state(), hal::HalState::Active);
  r.send_state(BridgeRig::state(2));
  r.send_ft(BridgeRig::ft(2, 84.8));
  EXPECT_EQ(r.read(f) & hal::kReadBad, 0);
  EXPECT_TRUE(r.hal->write(Vec6::Zero()));
  ASSERT_TRUE(r.hal->deactivate());
  EXPECT_EQ(r.hal->state(), hal::HalState::Inactive);
  EXPECT_FALSE(r.hal->write(Vec6::Zero())) << "a command after deactivate";
  EXPECT_TRUE(r.read(f) & hal::kReadNoData);
  EXPECT_EQ(r.hal->driver_faults(), hal::kDriverLifecycle);
}

TEST(HalLifecycle, ARobotThatGoesSilentInLockstepIsADriverFault) {
  BridgeRig r([](DaemonConfig& c) { c.lockstep = true; });
  r.send_state(BridgeRig::state(1));
  r.send_ft(BridgeRig::ft(1, 84.8));
  SensorFrame f;
  ASSERT_EQ(r.read(f) & hal::kReadBad, 0);
  r.hal->robot_silent();   // what the runner does after robot_hal.lockstep_timeout
  EXPECT_EQ(r.hal->state(), hal::HalState::Error);
  EXPECT_TRUE(r.read(f) & hal::kReadDriverFault);
  EXPECT_EQ(hal::driver_fault_names(r.hal->driver_faults()), "robot_silent");
}
