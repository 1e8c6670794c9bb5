// Inbound LCM messages cannot abort the daemon: the exact messages of the defect report
// (a string length field of 0 or below) fed through IoThread::on_message, the path every
// received datagram takes.
#include <gtest/gtest.h>

#include <cstdint>
#include <cstring>
#include <lcm/lcm-cpp.hpp>
#include <vector>

#include "coman/joint_state_t.hpp"
#include "coman/operator_command_t.hpp"
#include "daemon_config.hpp"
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
Bytes killer_operator(std::int32_t len) {
  operator_command_t m{};
  m.command = operator_command_t::CMD_HEARTBEAT;
  Bytes b = encode(m);           // 81 bytes: ... int32 1, '\0'
  b.pop_back();
  put_i32(b, 76, len);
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
  hal::SensorMailbox sensors;
  hal::CommandQueue commands;
  IoThread io{cfg, coman::test::stock_models(), *q, &sensors, &commands};   // not started: no bus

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
  ASSERT_EQ(b.size(), 80u);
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
  EXPECT_FALSE(r.sensors.has_value());
}
