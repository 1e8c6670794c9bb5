// Inbound LCM messages cannot abort the daemon and only valid ones get through:
//  - the exact messages of the defect report (a string length field of 0 or below) fed
//    through IoThread::on_message, the path every received datagram takes;
//  - a structure-aware fuzzer (inbound_fuzz.hpp) of every inbound type, 1e5 messages each,
//    through the decoders and on_message: nothing escapes, accepted exactly when a reference
//    parser written from msgs/*.lcm finds the message well formed and valid, with its values;
//    every refusal has a reason, and the per-reason counters add up;
//  - a burst of valid commands faster than the loop drains them: refused as inbox_full.
#include <gtest/gtest.h>

#include <array>
#include <cstdint>
#include <cstring>
#include <lcm/lcm-cpp.hpp>
#include <vector>

#include "coman/force_torque_t.hpp"
#include "coman/joint_state_t.hpp"
#include "coman/operator_command_t.hpp"
#include "daemon_config.hpp"
#include "inbound_fuzz.hpp"
#include "io_thread.hpp"
#include "test_support.hpp"

using namespace coman;
using namespace coman::daemon;

namespace {

using Bytes = std::vector<std::uint8_t>;

template <class T>
Bytes encode(const T& m) {
  Bytes b(static_cast<std::size_t>(m.getEncodedSize()));
  m.encode(b.data(), 0, static_cast<int>(b.size()));
  return b;
}

void put_i32(Bytes& b, std::size_t at, std::int32_t v) {
  const auto u = static_cast<std::uint32_t>(v);
  for (std::size_t i = 0; i < 4; ++i) b.at(at + i) = static_cast<std::uint8_t>(u >> (24 - 8 * i));
}

// The reported 80-byte operator command: the trajectory string's length field (at byte
// 76, after the fingerprint and the fixed fields) set to `len` and its NUL byte gone.
// The reported 80-byte killer, on today's layout: an operator_command_t whose trajectory
// length field is `len` and whose one string byte (the NUL) is missing.
Bytes killer_operator(std::int32_t len) {
  operator_command_t m{};
  m.command = operator_command_t::CMD_HEARTBEAT;
  Bytes b = encode(m);           // 121 bytes: fingerprint, utime, seq, run_id, 4 codes,
                                 // setpoint, int32 1, '\0', mac[32]
  const std::size_t at = 8 + 8 + 8 + 8 + 4 + 48;
  b.erase(b.begin() + static_cast<std::ptrdiff_t>(at + 4));
  put_i32(b, at, len);
  return b;
}

// A joint_state_t whose first joint_name has a length field of 0 (its NUL byte removed,
// so every later field is where a well-formed message has it).
Bytes killer_joint_state() {
  joint_state_t m{};
  m.num_joints = 6;
  m.joint_name = {"LA", "LK", "LH", "RH", "RK", "RA"};
  m.q = m.qdot = m.theta = m.theta_dot = m.tau = std::vector<double>(6, 0.0);
  Bytes b = encode(m);
  const std::size_t at = 8 + 8 + 8 + 1;   // fingerprint, utime, seq, num_joints
  put_i32(b, at, 0);
  b.erase(b.begin() + static_cast<std::ptrdiff_t>(at + 4), b.begin() + static_cast<std::ptrdiff_t>(at + 4 + 3));
  return b;
}

struct IoRig {
  DaemonConfig cfg = load_daemon_config(coman::test::source_path("config/daemon.yaml"));
  std::unique_ptr<Queues> q = std::make_unique<Queues>();
  LcmRobotBridge robot{cfg};   // the robot HAL's bridge, active
  IoThread io{cfg, coman::test::stock_models(), *q, &robot};   // not started: no bus
  hal::FrameChecker checker{hal::HalLimits{}};
  IoRig() { robot.on_activate(); }

  // The next frame the bridge delivered to the loop side (what the Hal would read).
  bool pop(SensorFrame& f) {
    robot.check_skipped(checker);
    return robot.read(0, 0.0, f) == hal::ReturnType::Ok;
  }

  void feed(const std::string& channel, Bytes b) {
    lcm::ReceiveBuffer rb{};
    rb.data = b.data();
    rb.data_size = static_cast<std::uint32_t>(b.size());
    io.on_message(&rb, channel);
  }
};

}  // namespace

TEST(InboundRegression, OperatorTrajectoryLengthZeroIsRejectedNotThrown) {
  IoRig r;
  const Bytes b = killer_operator(0);
  ASSERT_EQ(b.size(), 120u);
  EXPECT_NO_THROW(r.feed(r.cfg.channels.op, b));
  EXPECT_EQ(r.q->rejected.load(), 1);
  EXPECT_EQ(r.q->rejected_by[static_cast<int>(Reject::kBadLength)].load(), 1);
  InboundMsg in;
  EXPECT_FALSE(r.q->inbox.pop(in));
}

TEST(InboundRegression, OperatorTrajectoryLengthNegativeIsRejectedNotThrown) {
  IoRig r;
  for (std::int32_t len : {-1, -2, INT32_MIN}) {
    EXPECT_NO_THROW(r.feed(r.cfg.channels.op, killer_operator(len))) << len;
  }
  EXPECT_EQ(r.q->rejected.load(), 3);
  EXPECT_EQ(r.q->rejected_by[static_cast<int>(Reject::kBadLength)].load(), 3);
}

TEST(InboundRegression, JointNameLengthZeroIsRejectedNotThrown) {
  IoRig r;
  EXPECT_NO_THROW(r.feed(r.cfg.channels.robot_sensors, killer_joint_state()));
  EXPECT_EQ(r.q->rejected.load(), 1);
  EXPECT_EQ(r.q->rejected_by[static_cast<int>(Reject::kBadLength)].load(), 1);
  SensorFrame none;
  EXPECT_FALSE(r.pop(none));   // nothing reached the HAL
}

// ---- the fuzzer ------------------------------------------------------------------------

namespace {

SetpointLimits urdf_limits() {
  const auto& r = coman::test::stock_models()->lss.rigid;   // drive order
  SetpointLimits l;
  l.lower = r.lower;
  l.upper = r.upper;
  return l;
}

std::string channel_of(const DaemonConfig& c, fuzz::MsgType t) {
  switch (t) {
    case fuzz::MsgType::Operator: return c.channels.op;
    case fuzz::MsgType::Reference: return c.channels.reference;
    case fuzz::MsgType::Gains: return c.channels.gains;
    case fuzz::MsgType::JointState: return c.channels.robot_sensors;
    case fuzz::MsgType::ForceTorque: return c.channels.robot_ft;
  }
  return "";
}

constexpr int kMessagesPerType = 100000;

// kMessagesPerType mutated messages of type t through the decoder and (except gains, whose
// refusals are acknowledged on the bus this rig does not have) through on_message.
void fuzz_type(fuzz::MsgType t, std::uint64_t seed) {
  using M = fuzz::Fuzzer::Mutation;
  const SetpointLimits lim = urdf_limits();
  fuzz::Fuzzer fz(seed, lim);
  IoRig r;
  const std::string channel = channel_of(r.cfg, t);
  const bool via_io = t != fuzz::MsgType::Gains;
  std::array<std::int64_t, kRejectReasons> by_reason{};
  std::array<std::array<std::int64_t, 2>, fuzz::Fuzzer::kMutations> by_mutation{};   // [accepted, refused]
  std::int64_t failures = 0;
  auto fail = [&](const char* what, fuzz::Fuzzer::Mutation m, const fuzz::Outcome& o) {
    if (++failures <= 10)
      ADD_FAILURE() << fuzz::type_name(t) << ", mutation " << fuzz::Fuzzer::mutation_name(m) << ": " << what
                    << " (verdict " << reject_name(o.verdict.reason) << " '" << o.verdict.why << "', reference "
                    << (o.structural ? "well formed" : "malformed") << (o.valid ? ", valid" : "") << ")";
  };
  for (int k = 0; k < kMessagesPerType; ++k) {
    fuzz::Bytes b = fz.seed(t);
    const M m = fz.pick(t);
    fz.mutate(t, b, m);
    fuzz::Outcome o;
    ASSERT_NO_THROW(o = fuzz::judge(t, b, lim));
    const bool ok = o.verdict.ok();
    ++by_mutation[static_cast<std::size_t>(m)][ok ? 0 : 1];
    if (ok != o.valid) fail(ok ? "accepted a message the reference refuses" : "refused a valid message", m, o);
    if (!o.same_values) fail(ok ? "accepted with other values than the bytes hold" : "a refusal changed the frame", m, o);
    if (!ok) {
      ++by_reason[static_cast<std::size_t>(o.verdict.reason)];
      if (o.verdict.why.empty() || o.verdict.reason == Reject::kCount) fail("refused without a reason", m, o);
      if (!o.structural && !fuzz::is_structural(o.verdict.reason)) fail("malformed, refused for content", m, o);
      if (o.verdict.reason == Reject::kDecode) fail("the layout checks let the generated decoder refuse", m, o);
    }
    if (fuzz::Fuzzer::always_refused(t, m) && ok) fail("accepted a mutation that always breaks the message", m, o);
    if (fuzz::Fuzzer::always_refused(t, m) && !ok && !fuzz::Fuzzer::reason_fits(t, m, o.verdict.reason))
      fail("refused for another reason than the damage done", m, o);
    if (m == M::None && !ok) fail("refused an unmutated seed", m, o);
    if (via_io) {
      const std::int64_t before = r.q->rejected.load();
      ASSERT_NO_THROW(r.feed(channel, b));
      if (r.q->rejected.load() - before != (ok ? 0 : 1)) fail("on_message counted otherwise than the decoder", m, o);
      InboundMsg in;
      while (r.q->inbox.pop(in)) {
      }
    }
  }
  EXPECT_EQ(failures, 0);
  // Not vacuous: every applicable mutation ran, the seeds pass, most damage is refused, and
  // the mutations the reference judges alone yield both outcomes overall.
  std::int64_t accepted = 0, refused = 0;
  for (int i = 0; i < fuzz::Fuzzer::kMutations; ++i) {
    const auto m = static_cast<M>(i);
    if (!fuzz::Fuzzer::applies(t, m)) continue;
    EXPECT_GT(by_mutation[static_cast<std::size_t>(i)][0] + by_mutation[static_cast<std::size_t>(i)][1], 1000)
        << fuzz::Fuzzer::mutation_name(m);
    accepted += by_mutation[static_cast<std::size_t>(i)][0];
    refused += by_mutation[static_cast<std::size_t>(i)][1];
  }
  EXPECT_GT(by_mutation[static_cast<std::size_t>(M::None)][0], 1000);
  EXPECT_GT(refused, kMessagesPerType / 2);
  EXPECT_GT(accepted, kMessagesPerType / 20);
  // The daemon's counters: the total and per reason, as the decoder said.
  if (via_io) {
    std::int64_t total = 0;
    for (int i = 0; i < kRejectReasons; ++i) {
      EXPECT_EQ(r.q->rejected_by[i].load(), by_reason[static_cast<std::size_t>(i)]) << reject_name(static_cast<Reject>(i));
      total += by_reason[static_cast<std::size_t>(i)];
    }
    EXPECT_EQ(r.q->rejected.load(), total);
  }
  std::string summary;
  for (int i = 1; i < kRejectReasons; ++i)
    if (by_reason[static_cast<std::size_t>(i)] > 0)
      summary += std::string(" ") + reject_name(static_cast<Reject>(i)) + "=" + std::to_string(by_reason[static_cast<std::size_t>(i)]);
  std::printf("%s: %d messages, %lld accepted, %lld refused:%s\n", fuzz::type_name(t), kMessagesPerType,
              static_cast<long long>(accepted), static_cast<long long>(refused), summary.c_str());
}

}  // namespace

TEST(InboundFuzz, OperatorCommand) { fuzz_type(fuzz::MsgType::Operator, 101); }
TEST(InboundFuzz, JointReference) { fuzz_type(fuzz::MsgType::Reference, 202); }
TEST(InboundFuzz, GainsUpdate) { fuzz_type(fuzz::MsgType::Gains, 303); }
TEST(InboundFuzz, JointState) { fuzz_type(fuzz::MsgType::JointState, 404); }
TEST(InboundFuzz, ForceTorque) { fuzz_type(fuzz::MsgType::ForceTorque, 505); }

// A non-finite sensor value is the Hal's fault to raise (safe mode in the same tick), not a
// bad message: the frame gets through with the NaN in it.
TEST(InboundFuzz, NonFiniteSensorFramePassesToTheHal) {
  IoRig r;
  joint_state_t m{};
  m.num_joints = 6;
  m.joint_name = {"LA", "LK", "LH", "RH", "RK", "RA"};
  m.q = m.qdot = m.theta = m.theta_dot = m.tau = std::vector<double>(6, 0.0);
  m.q[2] = std::nan("");
  m.seq = 9;
  r.feed(r.cfg.channels.robot_sensors, fuzz::encode(m));
  force_torque_t ft{};   // the sample's other half (the bridge pairs them by seq)
  ft.seq = 9;
  r.feed(r.cfg.channels.robot_ft, fuzz::encode(ft));
  EXPECT_EQ(r.q->rejected.load(), 0);
  SensorFrame f;
  ASSERT_TRUE(r.pop(f));
  EXPECT_EQ(f.seq, 9);
  EXPECT_TRUE(std::isnan(f.q[2]));
  EXPECT_FALSE(f.all_finite());
}

// A burst of valid commands with nobody draining the inbox: the inbox takes what it holds,
// the rest is refused as inbox_full, and nothing throws.
TEST(InboundFuzz, BurstOfValidCommandsFillsTheInboxAndIsCounted) {
  IoRig r;
  operator_command_t m{};
  m.command = operator_command_t::CMD_HEARTBEAT;
  const fuzz::Bytes b = fuzz::encode(m);
  const int n = 1000;
  for (int i = 0; i < n; ++i) ASSERT_NO_THROW(r.feed(r.cfg.channels.op, b));
  const std::int64_t full = r.q->rejected_by[static_cast<int>(Reject::kInboxFull)].load();
  EXPECT_GT(full, 0);
  EXPECT_EQ(r.q->rejected.load(), full);
  InboundMsg in;
  std::int64_t queued = 0;
  while (r.q->inbox.pop(in)) ++queued;
  EXPECT_EQ(queued + full, n);
}
