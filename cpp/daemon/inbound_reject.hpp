// Why the I/O thread refused an inbound message.  One counter per reason in Queues, so the
// status can report them; the total stays in Queues::rejected (rejected_messages).
#pragma once

#include <cstdint>

namespace coman::daemon {

enum class Reject : std::uint8_t {
  kNone = 0,
  kTruncated,      // shorter than the type's layout needs (or than the 8-byte fingerprint)
  kFingerprint,    // not the type the channel carries
  kBadLength,      // a length or count field out of range: string length <= 0 or past the end,
                   // num_joints other than 6, a message over 2^31-1 bytes
  kBadString,      // a string whose last byte is not its NUL terminator, or with a NUL inside
  kTrailingBytes,  // longer than the layout: bytes after the last field
  kDecode,         // the generated decoder refused or threw (the checks above should leave none)
  kNonFinite,      // NaN or infinity in a field that must be finite
  kOutOfLimits,    // a set-point outside the URDF joint limits
  kBadCode,        // unknown command / mode / controller / phase code, a boolean not 0 or 1
  kBadGains,       // gains that fail the validation of a gains file
  kInboxFull,      // valid, but the loop's bounded inbox was full
  kWrongRun,       // a command carrying another run's id (another experiment, a replayed log)
  kBadMac,         // with lcm.auth_key_file set: a command whose HMAC does not verify
  kCount
};
inline constexpr int kRejectReasons = static_cast<int>(Reject::kCount);

// Short snake_case name ("bad_length"), for counters and logs.
const char* reject_name(Reject r);

}  // namespace coman::daemon
