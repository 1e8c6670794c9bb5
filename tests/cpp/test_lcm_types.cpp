// The C++ classes lcm-gen generates from msgs/*.lcm (target coman_msgs): every type
// encodes and decodes back to the same fields, refuses truncated input and a wrong
// fingerprint, and the fingerprints are distinct.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <set>
#include <string>
#include <vector>

#include "coman/controller_status_t.hpp"
#include "coman/force_torque_t.hpp"
#include "coman/gains_ack_t.hpp"
#include "coman/gains_update_t.hpp"
#include "coman/joint_reference_t.hpp"
#include "coman/joint_state_t.hpp"
#include "coman/operator_command_t.hpp"
#include "coman/voltage_command_t.hpp"
#include "coman/walk_state_t.hpp"

namespace {

template <class T>
std::vector<uint8_t> encode(const T& m) {
  std::vector<uint8_t> buf(static_cast<size_t>(m.getEncodedSize()));
  const int n = m.encode(buf.data(), 0, static_cast<int>(buf.size()));
  EXPECT_EQ(n, static_cast<int>(buf.size()));
  return buf;
}

// Encode, decode into a fresh object, and check the decoded object encodes to the same
// bytes (every field compared, since the encoding is a function of all of them).  Then
// every truncation and a corrupted fingerprint must be refused.
template <class T>
T round_trip(const T& m) {
  const auto bytes = encode(m);
  T d{};
  EXPECT_EQ(d.decode(bytes.data(), 0, static_cast<int>(bytes.size())), static_cast<int>(bytes.size()));
  EXPECT_EQ(encode(d), bytes) << T::getTypeName();
  for (size_t len : {size_t{0}, size_t{7}, size_t{8}, bytes.size() / 2, bytes.size() - 1}) {
    T t{};
    EXPECT_LT(t.decode(bytes.data(), 0, static_cast<int>(len)), 0) << T::getTypeName() << " length " << len;
  }
  auto bad = bytes;
  bad[3] ^= 0x40;
  T t{};
  EXPECT_LT(t.decode(bad.data(), 0, static_cast<int>(bad.size())), 0) << T::getTypeName();
  // Too small an output buffer is refused too.
  std::vector<uint8_t> small(bytes.size() - 1);
  EXPECT_LT(m.encode(small.data(), 0, static_cast<int>(small.size())), 0) << T::getTypeName();
  return d;
}

std::vector<double> ramp(int n, double a, double b) {
  std::vector<double> v(static_cast<size_t>(n));
  for (int i = 0; i < n; ++i) v[static_cast<size_t>(i)] = a + b * i;
  return v;
}

}  // namespace

TEST(LcmTypes, JointState) {
  coman::joint_state_t m{};
  m.utime = 1234567890123LL;
  m.seq = -5;
  m.num_joints = 6;
  m.joint_name = {"LA", "LK", "LH", "RH", "RK", "RA\xc3\xbc"};
  m.q = ramp(6, -0.3, 0.1);
  m.qdot = ramp(6, 1.5, -0.25);
  m.theta = ramp(6, 0.01, 1e-3);
  m.theta_dot = ramp(6, -2.0, 0.5);
  m.tau = ramp(6, 100.0, -33.3);
  const auto d = round_trip(m);
  EXPECT_EQ(d.utime, m.utime);
  EXPECT_EQ(d.seq, m.seq);
  EXPECT_EQ(d.joint_name, m.joint_name);
  EXPECT_EQ(d.q, m.q);
  EXPECT_EQ(d.tau, m.tau);

  coman::joint_state_t empty{};  // zero-length arrays
  EXPECT_EQ(round_trip(empty).num_joints, 0);
}

TEST(LcmTypes, ForceTorque) {
  coman::force_torque_t m{};
  m.utime = 42;
  m.seq = 43;
  for (int i = 0; i < 6; ++i) {
    m.left[i] = 10.0 * i - 1.0;
    m.right[i] = -std::ldexp(1.0, -i);
  }
  const auto d = round_trip(m);
  for (int i = 0; i < 6; ++i) {
    EXPECT_EQ(d.left[i], m.left[i]);
    EXPECT_EQ(d.right[i], m.right[i]);
  }
}

TEST(LcmTypes, VoltageCommand) {
  coman::voltage_command_t m{};
  m.utime = 1;
  m.seq = 2;
  m.sensor_seq = 3;
  m.num_drives = 6;
  m.volts = ramp(6, -24.0, 9.6);
  m.saturated = {true, false, false, false, false, true};
  m.slew_limited = {false, true, false, true, false, false};
  m.mode = coman::operator_command_t::MODE_WALK;
  const auto d = round_trip(m);
  EXPECT_EQ(d.volts, m.volts);
  EXPECT_EQ(d.saturated, m.saturated);
  EXPECT_EQ(d.slew_limited, m.slew_limited);
  EXPECT_EQ(d.mode, coman::operator_command_t::MODE_WALK);
}

TEST(LcmTypes, ControllerStatus) {
  coman::controller_status_t m{};
  m.utime = 99;
  m.seq = 100;
  m.phase = coman::controller_status_t::PHASE_RSS;
  m.controller = coman::controller_status_t::CONTROLLER_B;
  m.mode = coman::operator_command_t::MODE_BALANCE;
  m.tracking = true;
  m.cop_x = 0.0123;
  m.cop_valid = true;
  m.switching_margin = -0.004;
  m.switch_count = 7;
  m.last_switch_voltage_jump = 1.25;
  m.period_p50_us = 1000.0;
  m.period_p99_us = 1010.5;
  m.period_max_us = 1100.0;
  m.jitter_p99_us = 10.5;
  m.compute_p50_us = 12.0;
  m.compute_p99_us = 20.0;
  m.compute_max_us = 45.0;
  m.deadline_misses = 3;
  m.ticks = 1LL << 40;
  m.fault_flags = coman::controller_status_t::FAULT_WATCHDOG | coman::controller_status_t::FAULT_SWITCH_CONDITION;
  m.rejected_messages = 11;
  m.sensor_gaps = 12;
  m.saturated_mask = 0x21;
  m.dropped_records = 13;
  m.log_state = coman::controller_status_t::LOG_CAPPED;
  m.log_events = 1LL << 33;
  m.log_bytes = 1LL << 41;
  m.log_events_dropped = 14;
  m.log_events_unwritten = 15;
  const auto d = round_trip(m);
  EXPECT_EQ(d.phase, coman::controller_status_t::PHASE_RSS);
  EXPECT_EQ(d.fault_flags, 8 | 256);
  EXPECT_EQ(d.ticks, 1LL << 40);
  EXPECT_EQ(d.saturated_mask, 0x21);
  EXPECT_EQ(d.switching_margin, -0.004);
  EXPECT_EQ(d.dropped_records, 13);
  EXPECT_EQ(d.log_state, 2);
  EXPECT_EQ(d.log_events, 1LL << 33);
  EXPECT_EQ(d.log_bytes, 1LL << 41);
  EXPECT_EQ(d.log_events_dropped, 14);
  EXPECT_EQ(d.log_events_unwritten, 15);
}

TEST(LcmTypes, OperatorCommand) {
  coman::operator_command_t m{};
  m.utime = 5;
  m.seq = 6;
  m.command = coman::operator_command_t::CMD_SET_MODE;
  m.mode = coman::operator_command_t::MODE_WALK;
  m.controller = coman::controller_status_t::CONTROLLER_C;
  m.tracking = false;
  for (int i = 0; i < 6; ++i) m.setpoint[i] = 0.05 * i;
  m.trajectory = "trajectories/walk.csv";
  const auto d = round_trip(m);
  EXPECT_EQ(d.trajectory, m.trajectory);
  EXPECT_EQ(d.command, coman::operator_command_t::CMD_SET_MODE);
}

TEST(LcmTypes, JointReference) {
  coman::joint_reference_t m{};
  m.utime = 7;
  m.seq = 8;
  for (int i = 0; i < 6; ++i) {
    m.q[i] = 0.1 * i;
    m.qd[i] = -0.2 * i;
    m.qdd[i] = 0.3 * i;
    m.q3[i] = -0.4 * i;
    m.q4[i] = 0.5 * i;
  }
  m.phase = coman::controller_status_t::PHASE_LSS;
  const auto d = round_trip(m);
  EXPECT_EQ(d.q4[5], 2.5);
  EXPECT_EQ(d.phase, coman::controller_status_t::PHASE_LSS);
}

TEST(LcmTypes, GainsUpdateAndAck) {
  coman::gains_update_t u{};
  u.utime = 9;
  u.seq = 10;
  u.phase = coman::controller_status_t::PHASE_DS;
  u.controller = coman::controller_status_t::CONTROLLER_A;
  for (int i = 0; i < 6; ++i) {
    u.K_m1[i] = 33.0;
    u.K_m2[i] = 0.5;
    u.K_j1[i] = 0.0;
    u.K_j2[i] = -1.34 + 0.1 * i;
  }
  EXPECT_EQ(round_trip(u).K_j2[0], -1.34);

  coman::gains_ack_t a{};
  a.utime = 11;
  a.request_seq = 10;
  a.accepted = false;
  a.reason = "K_m1[2] must be > 0";
  const auto d = round_trip(a);
  EXPECT_EQ(d.request_seq, 10);
  EXPECT_FALSE(d.accepted);
  EXPECT_EQ(d.reason, a.reason);
  a.reason.clear();
  EXPECT_EQ(round_trip(a).reason, "");
}

TEST(LcmTypes, WalkState) {
  coman::walk_state_t m{};
  m.utime = 13;
  m.seq = 14;
  m.phase = coman::controller_status_t::PHASE_RSS;
  m.mode = coman::operator_command_t::MODE_WALK;
  for (int i = 0; i < 6; ++i) {
    m.q_d[i] = 0.01 * i;
    m.qd_d[i] = -0.02 * i;
  }
  m.com_x_d = 0.1;
  m.com_x = 0.099;
  m.com_z = 0.55;
  m.cop_x = 0.12;
  m.cop_valid = true;
  m.support_sole_x = 0.2;
  m.switching_margin = 0.003;
  m.volts_jump = 0.0;
  const auto d = round_trip(m);
  EXPECT_EQ(d.com_z, 0.55);
  EXPECT_TRUE(d.cop_valid);
}

TEST(LcmTypes, FingerprintsDistinctAndNamed) {
  const std::vector<std::pair<int64_t, std::string>> types = {
      {coman::controller_status_t::getHash(), coman::controller_status_t::getTypeName()},
      {coman::force_torque_t::getHash(), coman::force_torque_t::getTypeName()},
      {coman::gains_ack_t::getHash(), coman::gains_ack_t::getTypeName()},
      {coman::gains_update_t::getHash(), coman::gains_update_t::getTypeName()},
      {coman::joint_reference_t::getHash(), coman::joint_reference_t::getTypeName()},
      {coman::joint_state_t::getHash(), coman::joint_state_t::getTypeName()},
      {coman::operator_command_t::getHash(), coman::operator_command_t::getTypeName()},
      {coman::voltage_command_t::getHash(), coman::voltage_command_t::getTypeName()},
      {coman::walk_state_t::getHash(), coman::walk_state_t::getTypeName()},
  };
  std::set<int64_t> hashes;
  for (const auto& t : types) {
    EXPECT_NE(t.first, 0) << t.second;
    hashes.insert(t.first);
  }
  EXPECT_EQ(hashes.size(), types.size());
  EXPECT_STREQ(coman::joint_state_t::getTypeName(), "joint_state_t");

  // A message of one type is refused by every other type's decoder.
  coman::gains_ack_t a{};
  a.reason = "x";
  const auto bytes = encode(a);
  coman::gains_update_t u{};
  EXPECT_LT(u.decode(bytes.data(), 0, static_cast<int>(bytes.size())), 0);
}
