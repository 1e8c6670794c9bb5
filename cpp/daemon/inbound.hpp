// Raw LCM payloads of the daemon's inbound channels -> the values the loop takes, checked.
// Pure functions of the bytes (and the joint limits): nothing a message holds makes them
// throw (only memory exhaustion could, std::bad_alloc) and they never read past `size`.
// Every length and count field is checked against the type's layout before the generated
// decoder runs, because lcm-gen's C++ decoder trusts them: a string length of 0
// or below makes it call std::string::assign with length -1 (std::length_error, and signed
// overflow for INT32_MIN), a negative count resizes a vector to 2^64-1.  The decoder then
// runs inside a catch-all anyway.  Order of checks, first failure wins:
//   size >= 8 and the fingerprint -> the layout (fixed fields present, each string length
//   >= 1 and inside the message, its NUL last and none before, num_joints == 6, no bytes
//   after the last field) -> the generated decode -> finiteness -> codes (command, mode,
//   controller, phase, booleans 0/1) -> ranges (set-points inside the URDF joint limits,
//   gains).
// Sensor frames are not checked for finiteness or range here: a NaN from the robot is a
// sensor fault the Hal wrapper must see (safe mode in the same tick), not a bad message.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "coman/core/sensor_frame.hpp"
#include "inbound_reject.hpp"
#include "messages.hpp"

namespace coman::daemon {

struct Verdict {
  Reject reason = Reject::kNone;
  std::string why;        // names the type, the field and what was expected ("" when accepted)
  bool decoded = false;   // the bytes decoded into the type (utime and seq are readable)
  bool ok() const { return reason == Reject::kNone; }
};

// The limits an operator set-point and a streamed reference's positions are checked against, drive order (rad): the URDF joint
// limits (the LSS model's order is the drive order).
struct SetpointLimits {
  Vec6 lower = Vec6::Zero(), upper = Vec6::Zero();
};

// operator_command_t -> InboundMsg kOperator.  `out` is written only when accepted.
Verdict decode_operator(const void* data, std::size_t size, const SetpointLimits& limits, InboundMsg& out);
// joint_reference_t -> InboundMsg kReference; its positions q must lie inside `limits` (the
// set-point's bounds: a reference stream may not drive a joint where a set-point may not).
Verdict decode_reference(const void* data, std::size_t size, const SetpointLimits& limits, InboundMsg& out);
// gains_update_t -> InboundMsg kGains.  When rejected with `decoded` set, out.utime and
// out.seq hold the request's, so the refusal can be acknowledged with `why`.
Verdict decode_gains(const void* data, std::size_t size, InboundMsg& out);
// Where a command may come from (docs/daemon.md "Commands only from where they belong"):
// this run's id, and with a key every command's HMAC-SHA256 must verify.
struct Origin {
  std::int64_t run_id = 0;
  std::vector<std::uint8_t> key;   // lcm.auth_key_file's bytes; empty: no authentication
};
inline constexpr std::size_t kMacBytes = 32;
// After a command decoded: its run id (the decoded field) and, with a key, its mac (the
// message's last 32 bytes, computed over the message with them zeroed).
Verdict check_origin(const void* data, std::size_t size, std::int64_t run_id, const Origin& o);
// A command's verdict after its origin: when the bytes decoded (accepted, or refused for
// their content), a wrong run id or a bad mac is the reason instead (such a message is not
// this daemon's to judge or answer).  What the I/O thread applies to operator, reference and
// gains messages.
Verdict with_origin(const Verdict& decoded, const void* data, std::size_t size, const Origin& o);
// joint_state_t (robot HAL) -> frame.utime, seq, q, qdot, theta, theta_dot, tau; the
// other fields of `frame` are left alone, and all of it when rejected.  names_in_drive_order
// (when given): whether joint_name[] is LA LK LH RH RK RA (the robot bridge refuses the
// sample otherwise; a well-formed message either way).
Verdict decode_joint_state(const void* data, std::size_t size, SensorFrame& frame,
                           bool* names_in_drive_order = nullptr);
// force_torque_t (robot HAL) -> frame.ft_left, ft_right and its seq.
Verdict decode_force_torque(const void* data, std::size_t size, SensorFrame& frame, std::int64_t& seq);

}  // namespace coman::daemon
