#include "inbound.hpp"

#include <climits>
#include <cmath>
#include <cstring>
#include <exception>

#include "coman/core/controller_registry.hpp"
#include "coman/core/gains.hpp"
#include "coman/force_torque_t.hpp"
#include "coman/gains_update_t.hpp"
#include "coman/joint_reference_t.hpp"
#include "coman/joint_state_t.hpp"
#include "coman/operator_command_t.hpp"
#include "hmac_sha256.hpp"

namespace coman::daemon {

const char* reject_name(Reject r) {
  switch (r) {
    case Reject::kNone: return "none";
    case Reject::kTruncated: return "truncated";
    case Reject::kFingerprint: return "fingerprint";
    case Reject::kBadLength: return "bad_length";
    case Reject::kBadString: return "bad_string";
    case Reject::kTrailingBytes: return "trailing_bytes";
    case Reject::kDecode: return "decode";
    case Reject::kNonFinite: return "non_finite";
    case Reject::kOutOfLimits: return "out_of_limits";
    case Reject::kBadCode: return "bad_code";
    case Reject::kBadGains: return "bad_gains";
    case Reject::kInboxFull: return "inbox_full";
    case Reject::kWrongRun: return "wrong_run";
    case Reject::kBadMac: return "bad_mac";
    case Reject::kCount: break;
  }
  return "unknown";
}

namespace {

// "0 (A), 1 (B) or 2 (C)": the registered controllers' wire codes (controller_registry.hpp).
std::string controller_codes() {
  const auto cs = registered_controllers();
  std::string s;
  for (std::size_t i = 0; i < cs.size(); ++i)
    s += (i == 0 ? "" : i + 1 == cs.size() ? " or " : ", ") + std::to_string(cs[i]->code) + " (" + cs[i]->name + ")";
  return s;
}

Verdict refuse(Reject r, std::string why, bool decoded = false) {
  Verdict v;
  v.reason = r;
  v.why = std::move(why);
  v.decoded = decoded;
  return v;
}

// Walks the big-endian wire layout of a message without trusting any field.
class Layout {
 public:
  Layout(const void* data, std::size_t size, const char* type)
      : p_(static_cast<const std::uint8_t*>(data)), n_(size), type_(type) {}

  std::size_t left() const { return n_ - pos_; }
  std::string field(const char* name, int index = -1) const {
    return std::string(type_) + "." + name + (index >= 0 ? "[" + std::to_string(index) + "]" : "");
  }

  // The 8-byte fingerprint must be `hash`, the type's.
  bool fingerprint(std::int64_t hash, Verdict& v) {
    if (n_ > static_cast<std::size_t>(INT_MAX))
      return fail(v, Reject::kBadLength, std::string(type_) + ": " + std::to_string(n_) + " bytes, over the 2^31-1 an LCM decoder takes");
    if (n_ < 8 || p_ == nullptr)
      return fail(v, Reject::kTruncated, std::string(type_) + ": " + std::to_string(n_) + " bytes, shorter than the 8-byte fingerprint");
    if (static_cast<std::int64_t>(u64()) != hash)
      return fail(v, Reject::kFingerprint, std::string(type_) + ": wrong fingerprint (another type or version)");
    return true;
  }
  // `k` bytes of fixed-size fields follow.
  bool fixed(std::size_t k, const char* what, Verdict& v) {
    if (left() < k)
      return fail(v, Reject::kTruncated, std::string(type_) + ": truncated in " + what + " (" + std::to_string(k) +
                                             " bytes needed, " + std::to_string(left()) + " left)");
    pos_ += k;
    return true;
  }
  bool int8(std::int8_t& x, const char* what, Verdict& v) {
    if (!fixed(1, what, v)) return false;
    x = static_cast<std::int8_t>(p_[pos_ - 1]);
    return true;
  }
  // An LCM string: int32 length counting the NUL terminator, then the bytes.  `index` >= 0
  // for an element of a string array (the name is built only for a refusal).
  bool string(const char* name, int index, Verdict& v) {
    if (left() < 4) return fail(v, Reject::kTruncated, field(name, index) + ": truncated before the string length");
    const auto len = static_cast<std::int32_t>(u32());
    if (len <= 0)
      return fail(v, Reject::kBadLength,
                  field(name, index) + ": string length " + std::to_string(len) + ", must be >= 1 (it counts the NUL)");
    if (static_cast<std::size_t>(len) > left())
      return fail(v, Reject::kBadLength, field(name, index) + ": string length " + std::to_string(len) +
                                             " past the end of the message (" + std::to_string(left()) + " bytes left)");
    const std::uint8_t* s = p_ + pos_;
    pos_ += static_cast<std::size_t>(len);
    if (s[len - 1] != 0)
      return fail(v, Reject::kBadString, field(name, index) + ": string does not end in its NUL terminator");
    // A NUL inside would make the C decoder (strlen) and the C++ one (the length) disagree.
    if (std::memchr(s, 0, static_cast<std::size_t>(len - 1)) != nullptr)
      return fail(v, Reject::kBadString, field(name, index) + ": string has a NUL before its end");
    return true;
  }
  // Nothing may follow the last field.
  bool end(Verdict& v) {
    if (left() != 0)
      return fail(v, Reject::kTrailingBytes, std::string(type_) + ": " + std::to_string(left()) + " bytes after the last field");
    return true;
  }

 private:
  static bool fail(Verdict& v, Reject r, std::string why) {
    v = refuse(r, std::move(why));
    return false;
  }
  std::uint64_t u64() {
    std::uint64_t x = 0;
    for (int i = 0; i < 8; ++i) x = (x << 8) | p_[pos_++];
    return x;
  }
  std::uint32_t u32() {
    std::uint32_t x = 0;
    for (int i = 0; i < 4; ++i) x = (x << 8) | p_[pos_++];
    return x;
  }

  const std::uint8_t* p_;
  std::size_t n_, pos_ = 0;
  const char* type_;
};

// The generated decoder, after the layout has been checked: it must consume every byte, and
// nothing it throws escapes.
template <class M>
bool generated_decode(const void* data, std::size_t size, M& m, Verdict& v) {
  try {
    if (m.decode(data, 0, static_cast<int>(size)) == static_cast<int>(size)) return true;
    v = refuse(Reject::kDecode, std::string(M::getTypeName()) + ": the generated decoder refused the bytes");
  } catch (const std::exception& e) {
    v = refuse(Reject::kDecode, std::string(M::getTypeName()) + ": the generated decoder threw: " + e.what());
  } catch (...) {
    v = refuse(Reject::kDecode, std::string(M::getTypeName()) + ": the generated decoder threw");
  }
  return false;
}

bool all_finite(const double* x, int n) {
  for (int i = 0; i < n; ++i)
    if (!std::isfinite(x[i])) return false;
  return true;
}

bool is_bool(std::int8_t b) { return b == 0 || b == 1; }

Vec6 vec6(const double* x) { return Vec6(Eigen::Map<const Vec6>(x)); }

constexpr std::size_t kDoubles6 = 6 * sizeof(double);

}  // namespace

Verdict with_origin(const Verdict& decoded, const void* data, std::size_t size, const Origin& o) {
  if (!(decoded.ok() || decoded.decoded) || size < 32) return decoded;
  const auto* p = static_cast<const std::uint8_t*>(data);
  std::uint64_t id = 0;
  for (int i = 24; i < 32; ++i) id = (id << 8) | p[i];   // run_id: the third int64 after the fingerprint
  const Verdict v = check_origin(data, size, static_cast<std::int64_t>(id), o);
  return v.ok() ? decoded : v;
}

Verdict check_origin(const void* data, std::size_t size, std::int64_t run_id, const Origin& o) {
  if (run_id != o.run_id)
    return refuse(Reject::kWrongRun, "run_id " + std::to_string(run_id) + " is not this daemon's run (" +
                                         std::to_string(o.run_id) + ")", true);
  if (o.key.empty()) return Verdict{};
  if (size < kMacBytes) return refuse(Reject::kBadMac, "no room for a mac", true);
  // The mac is the message's last field: HMAC over the bytes before it and 32 zero bytes.
  const auto* p = static_cast<const std::uint8_t*>(data);
  static const std::uint8_t zeros[kMacBytes] = {0};
  const Sha256Digest d = hmac_sha256(o.key.data(), o.key.size(), p, size - kMacBytes, zeros, kMacBytes);
  if (!digest_equal(d.data(), p + size - kMacBytes, kMacBytes))
    return refuse(Reject::kBadMac, "mac does not verify with lcm.auth_key_file", true);
  Verdict ok;
  ok.decoded = true;
  return ok;
}

Verdict decode_operator(const void* data, std::size_t size, const SetpointLimits& limits, InboundMsg& out) {
  Verdict v;
  Layout w(data, size, "operator_command_t");
  // utime, seq, run_id, command, mode, controller, tracking, setpoint[6], trajectory, mac.
  if (!w.fingerprint(operator_command_t::getHash(), v) || !w.fixed(8 + 8 + 8 + 4 + kDoubles6, "the fixed fields", v) ||
      !w.string("trajectory", -1, v) || !w.fixed(kMacBytes, "mac", v) || !w.end(v))
    return v;
  operator_command_t m;
  if (!generated_decode(data, size, m, v)) return v;
  if (!all_finite(m.setpoint, 6)) return refuse(Reject::kNonFinite, "operator_command_t.setpoint: NaN or infinity", true);
  if (m.command < kCmdHeartbeat || m.command > kCmdReset)
    return refuse(Reject::kBadCode, "operator_command_t.command: " + std::to_string(m.command) + ", must be a CMD_* code 0..5", true);
  if (m.command == kCmdSetMode && (m.mode < 0 || m.mode > static_cast<int>(Mode::Damp)))
    return refuse(Reject::kBadCode, "operator_command_t.mode: " + std::to_string(m.mode) + ", must be a MODE_* code 0..6", true);
  if (m.command == kCmdSetController && !find_controller(m.controller))
    return refuse(Reject::kBadCode, "operator_command_t.controller: " + std::to_string(m.controller) + ", must be " + controller_codes(), true);
  if (!is_bool(m.tracking))
    return refuse(Reject::kBadCode, "operator_command_t.tracking: boolean byte " + std::to_string(m.tracking) + ", must be 0 or 1", true);
  if (m.command == kCmdSetSetpoint) {
    for (int i = 0; i < 6; ++i)
      if (!(m.setpoint[i] >= limits.lower[i] && m.setpoint[i] <= limits.upper[i]))
        return refuse(Reject::kOutOfLimits, "operator_command_t.setpoint[" + std::to_string(i) + "]: " + std::to_string(m.setpoint[i]) +
                                                " rad outside the joint limits [" + std::to_string(limits.lower[i]) + ", " +
                                                std::to_string(limits.upper[i]) + "]", true);
  }
  out = InboundMsg{};
  out.kind = InboundMsg::kOperator;
  out.utime = m.utime;
  out.seq = m.seq;
  out.run_id = m.run_id;
  out.command = m.command;
  out.mode = m.mode;
  out.controller = m.controller;
  out.tracking = m.tracking != 0;
  out.setpoint = vec6(m.setpoint);
  return v;
}

Verdict decode_reference(const void* data, std::size_t size, const SetpointLimits& limits, InboundMsg& out) {
  Verdict v;
  Layout w(data, size, "joint_reference_t");
  // utime, seq, run_id, q, qd, qdd, q3, q4, phase, mac.
  if (!w.fingerprint(joint_reference_t::getHash(), v) ||
      !w.fixed(8 + 8 + 8 + 5 * kDoubles6 + 1 + kMacBytes, "the fixed fields", v) || !w.end(v))
    return v;
  joint_reference_t m;
  if (!generated_decode(data, size, m, v)) return v;
  if (!all_finite(m.q, 6) || !all_finite(m.qd, 6) || !all_finite(m.qdd, 6) || !all_finite(m.q3, 6) || !all_finite(m.q4, 6))
    return refuse(Reject::kNonFinite, "joint_reference_t: NaN or infinity in q, qd, qdd, q3 or q4", true);
  if (m.phase < 0 || m.phase > 2)
    return refuse(Reject::kBadCode, "joint_reference_t.phase: " + std::to_string(m.phase) + ", must be 0 (DS), 1 (LSS) or 2 (RSS)", true);
  for (int i = 0; i < 6; ++i)
    if (!(m.q[i] >= limits.lower[i] && m.q[i] <= limits.upper[i]))
      return refuse(Reject::kOutOfLimits, "joint_reference_t.q[" + std::to_string(i) + "]: " + std::to_string(m.q[i]) +
                                              " rad outside the joint limits [" + std::to_string(limits.lower[i]) + ", " +
                                              std::to_string(limits.upper[i]) + "]", true);
  out = InboundMsg{};
  out.kind = InboundMsg::kReference;
  out.utime = m.utime;
  out.seq = m.seq;
  out.run_id = m.run_id;
  out.reference.q = vec6(m.q);
  out.reference.qd = vec6(m.qd);
  out.reference.qdd = vec6(m.qdd);
  out.reference.q3 = vec6(m.q3);
  out.reference.q4 = vec6(m.q4);
  out.phase = m.phase;
  return v;
}

Verdict decode_gains(const void* data, std::size_t size, InboundMsg& out) {
  Verdict v;
  Layout w(data, size, "gains_update_t");
  // utime, seq, run_id, phase, controller, K_m1, K_m2, K_j1, K_j2, mac.
  if (!w.fingerprint(gains_update_t::getHash(), v) ||
      !w.fixed(8 + 8 + 8 + 2 + 4 * kDoubles6 + kMacBytes, "the fixed fields", v) || !w.end(v))
    return v;
  gains_update_t m;
  if (!generated_decode(data, size, m, v)) return v;
  out = InboundMsg{};
  out.kind = InboundMsg::kGains;
  out.utime = m.utime;
  out.seq = m.seq;
  out.run_id = m.run_id;
  // The texts are the gains_ack_t reasons (what a gains file would be refused for).
  if (m.phase < 0 || m.phase > 2) return refuse(Reject::kBadCode, "phase must be 0 (DS), 1 (LSS) or 2 (RSS)", true);
  const ControllerInfo* ci = find_controller(m.controller);
  if (!ci) return refuse(Reject::kBadCode, "controller must be " + controller_codes(), true);
  out.gains_phase = m.phase;
  out.gains_controller = m.controller;
  out.gains.K_m1 = vec6(m.K_m1);
  out.gains.K_m2 = vec6(m.K_m2);
  out.gains.K_j1 = vec6(m.K_j1);
  out.gains.K_j2 = vec6(m.K_j2);
  const std::string why = check_phase_gains(*ci, out.gains);
  if (!why.empty()) {
    const bool finite = out.gains.K_m1.allFinite() && out.gains.K_m2.allFinite() && out.gains.K_j1.allFinite() &&
                        out.gains.K_j2.allFinite();
    return refuse(finite ? Reject::kBadGains : Reject::kNonFinite, why, true);
  }
  return v;
}

Verdict decode_joint_state(const void* data, std::size_t size, SensorFrame& frame, bool* names_in_drive_order) {
  Verdict v;
  Layout w(data, size, "joint_state_t");
  std::int8_t n = 0;
  if (!w.fingerprint(joint_state_t::getHash(), v) || !w.fixed(8 + 8, "utime, seq", v) || !w.int8(n, "num_joints", v))
    return v;
  if (n != kNumDrives)
    return refuse(Reject::kBadLength, "joint_state_t.num_joints: " + std::to_string(n) + ", must be " + std::to_string(kNumDrives));
  for (int i = 0; i < kNumDrives; ++i)
    if (!w.string("joint_name", i, v)) return v;
  if (!w.fixed(5 * kDoubles6, "q, qdot, theta, theta_dot, tau", v) || !w.end(v)) return v;
  joint_state_t m;
  if (!generated_decode(data, size, m, v)) return v;
  frame.utime = m.utime;
  frame.seq = m.seq;
  frame.q = vec6(m.q.data());
  frame.qdot = vec6(m.qdot.data());
  frame.theta = vec6(m.theta.data());
  frame.theta_dot = vec6(m.theta_dot.data());
  frame.tau = vec6(m.tau.data());
  if (names_in_drive_order) {
    *names_in_drive_order = true;
    for (int i = 0; i < kNumDrives; ++i)
      if (m.joint_name[static_cast<std::size_t>(i)] != kDriveNames[i]) *names_in_drive_order = false;
  }
  return v;
}

Verdict decode_force_torque(const void* data, std::size_t size, SensorFrame& frame, std::int64_t& seq) {
  Verdict v;
  Layout w(data, size, "force_torque_t");
  if (!w.fingerprint(force_torque_t::getHash(), v) || !w.fixed(8 + 8 + 2 * kDoubles6, "the fixed fields", v) || !w.end(v))
    return v;
  force_torque_t m;
  if (!generated_decode(data, size, m, v)) return v;
  frame.ft_left = Eigen::Map<const Wrench>(m.left);
  frame.ft_right = Eigen::Map<const Wrench>(m.right);
  seq = m.seq;
  return v;
}

}  // namespace coman::daemon
