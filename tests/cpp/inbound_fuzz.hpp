// A structure-aware fuzzer of the daemon's inbound LCM types, shared by
// tests/cpp/test_inbound_fuzz.cpp and bench/fuzz_inbound.cpp.
//
//  - The spec side: each type's fields transcribed from msgs/*.lcm into a table, and a
//    reference parser driven by that table (written apart from cpp/daemon/inbound.cpp, so
//    the two are checked against each other).  It records where every field lies, which is
//    what makes the mutations structure-aware.
//  - Seeds: valid messages encoded by the generated encoders.
//  - Mutations: length and count fields (0, negative, huge, shifted), truncation, extra
//    bytes, NaN/Inf in doubles, out-of-range codes, out-of-limit values, random bytes after
//    a valid fingerprint, bit flips, bursts, another type's message, several at once.
//  - judge(): the decoder's verdict beside the reference's: accepted exactly when the
//    reference finds the message well formed and valid, and then with the same values.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <random>
#include <string>
#include <vector>

#include "coman/core/gains.hpp"
#include "coman/force_torque_t.hpp"
#include "coman/gains_update_t.hpp"
#include "coman/joint_reference_t.hpp"
#include "coman/joint_state_t.hpp"
#include "coman/operator_command_t.hpp"
#include "inbound.hpp"

namespace coman::fuzz {

using Bytes = std::vector<std::uint8_t>;
using daemon::Reject;
using daemon::SetpointLimits;
using daemon::Verdict;

enum class MsgType { Operator, Reference, Gains, JointState, ForceTorque };
inline constexpr MsgType kAllTypes[] = {MsgType::Operator, MsgType::Reference, MsgType::Gains,
                                        MsgType::JointState, MsgType::ForceTorque};

inline const char* type_name(MsgType t) {
  switch (t) {
    case MsgType::Operator: return "operator_command_t";
    case MsgType::Reference: return "joint_reference_t";
    case MsgType::Gains: return "gains_update_t";
    case MsgType::JointState: return "joint_state_t";
    case MsgType::ForceTorque: return "force_torque_t";
  }
  return "?";
}

inline std::int64_t type_hash(MsgType t) {
  switch (t) {
    case MsgType::Operator: return operator_command_t::getHash();
    case MsgType::Reference: return joint_reference_t::getHash();
    case MsgType::Gains: return gains_update_t::getHash();
    case MsgType::JointState: return joint_state_t::getHash();
    case MsgType::ForceTorque: return force_torque_t::getHash();
  }
  return 0;
}

// ---- the spec: msgs/*.lcm as a table --------------------------------------------------

enum class Kind {
  I64,     // int64_t
  I8,      // int8_t code
  Bool,    // boolean: one byte, 0 or 1
  F64x6,   // double[6]
  Str,     // string
  Count,   // int8_t count of the variable arrays that follow (joint_state_t.num_joints)
  StrArr,  // string[count]
  F64Arr,  // double[count]
  RunId,   // int64_t run_id of a command (judged by its origin, not its content)
  Mac,     // byte[32] of a command (all zero without a key)
};
struct FieldSpec {
  const char* name;
  Kind kind;
};

inline const std::vector<FieldSpec>& schema(MsgType t) {
  static const std::vector<FieldSpec> op = {{"utime", Kind::I64},      {"seq", Kind::I64},       {"run_id", Kind::RunId},
                                            {"command", Kind::I8},     {"mode", Kind::I8},       {"controller", Kind::I8},
                                            {"tracking", Kind::Bool},  {"setpoint", Kind::F64x6}, {"trajectory", Kind::Str},
                                            {"mac", Kind::Mac}};
  static const std::vector<FieldSpec> ref = {{"utime", Kind::I64}, {"seq", Kind::I64},  {"run_id", Kind::RunId},
                                             {"q", Kind::F64x6},   {"qd", Kind::F64x6}, {"qdd", Kind::F64x6},
                                             {"q3", Kind::F64x6},  {"q4", Kind::F64x6}, {"phase", Kind::I8},
                                             {"mac", Kind::Mac}};
  static const std::vector<FieldSpec> gains = {{"utime", Kind::I64},     {"seq", Kind::I64},      {"run_id", Kind::RunId},
                                               {"phase", Kind::I8},      {"controller", Kind::I8}, {"K_m1", Kind::F64x6},
                                               {"K_m2", Kind::F64x6},    {"K_j1", Kind::F64x6},    {"K_j2", Kind::F64x6},
                                               {"mac", Kind::Mac}};
  static const std::vector<FieldSpec> js = {{"utime", Kind::I64},     {"seq", Kind::I64},      {"num_joints", Kind::Count},
                                            {"joint_name", Kind::StrArr}, {"q", Kind::F64Arr}, {"qdot", Kind::F64Arr},
                                            {"theta", Kind::F64Arr},  {"theta_dot", Kind::F64Arr}, {"tau", Kind::F64Arr}};
  static const std::vector<FieldSpec> ft = {{"utime", Kind::I64}, {"seq", Kind::I64}, {"left", Kind::F64x6},
                                            {"right", Kind::F64x6}};
  switch (t) {
    case MsgType::Operator: return op;
    case MsgType::Reference: return ref;
    case MsgType::Gains: return gains;
    case MsgType::JointState: return js;
    case MsgType::ForceTorque: return ft;
  }
  return ft;
}

// Where one scalar of the message lies (a double, an int, a length or count field).
struct Slot {
  Kind kind;           // I64, I8, Bool, Count, Str (a string length field), or F64x6 (one double)
  std::size_t offset;  // first byte
};

struct Parsed {
  bool structural = false;   // well formed: layout, lengths, strings, no extra bytes, count 6
  std::string problem;       // what is not (empty when structural)
  std::vector<std::int64_t> ints;   // I64, I8, Bool, Count, in field order
  std::vector<double> dbls;         // every double, in field order
  std::vector<std::string> strs;    // every string, in field order
  std::vector<Slot> slots;          // layout of every scalar read so far
  std::int64_t run_id = 0;          // a command's run_id (the fuzz rig's daemon runs as run 0)
};

inline std::uint64_t be(const Bytes& b, std::size_t at, int n) {
  std::uint64_t x = 0;
  for (int i = 0; i < n; ++i) x = (x << 8) | b[at + static_cast<std::size_t>(i)];
  return x;
}

// The reference parser: walks the table, trusting nothing.
inline Parsed parse(MsgType t, const Bytes& b) {
  Parsed p;
  std::size_t pos = 0;
  auto need = [&](std::size_t k) { return b.size() - pos >= k; };
  auto bad = [&](const std::string& why) {
    p.problem = why;
    return p;
  };
  if (!need(8)) return bad("no fingerprint");
  if (static_cast<std::int64_t>(be(b, 0, 8)) != type_hash(t)) return bad("fingerprint");
  pos = 8;
  int count = -1;
  auto read_string = [&](const char* name) -> bool {
    if (!need(4)) return p.problem = std::string(name) + " length missing", false;
    p.slots.push_back({Kind::Str, pos});
    const auto len = static_cast<std::int32_t>(static_cast<std::uint32_t>(be(b, pos, 4)));
    pos += 4;
    if (len < 1 || static_cast<std::size_t>(len) > b.size() - pos)
      return p.problem = std::string(name) + " length " + std::to_string(len), false;
    const std::size_t n = static_cast<std::size_t>(len);
    if (b[pos + n - 1] != 0) return p.problem = std::string(name) + " not NUL-terminated", false;
    for (std::size_t i = 0; i + 1 < n; ++i)
      if (b[pos + i] == 0) return p.problem = std::string(name) + " has an inner NUL", false;
    p.strs.emplace_back(reinterpret_cast<const char*>(b.data() + pos), n - 1);
    pos += n;
    return true;
  };
  auto read_doubles = [&](const char* name, int n) -> bool {
    if (!need(8 * static_cast<std::size_t>(n))) return p.problem = std::string(name) + " truncated", false;
    for (int i = 0; i < n; ++i) {
      p.slots.push_back({Kind::F64x6, pos});
      const std::uint64_t u = be(b, pos, 8);
      double d;
      std::memcpy(&d, &u, 8);
      p.dbls.push_back(d);
      pos += 8;
    }
    return true;
  };
  for (const FieldSpec& f : schema(t)) {
    switch (f.kind) {
      case Kind::I64:
        if (!need(8)) return bad(std::string(f.name) + " truncated");
        p.slots.push_back({f.kind, pos});
        p.ints.push_back(static_cast<std::int64_t>(be(b, pos, 8)));
        pos += 8;
        break;
      case Kind::I8:
      case Kind::Bool:
      case Kind::Count:
        if (!need(1)) return bad(std::string(f.name) + " truncated");
        p.slots.push_back({f.kind, pos});
        p.ints.push_back(static_cast<std::int8_t>(b[pos]));
        if (f.kind == Kind::Count) {
          count = static_cast<std::int8_t>(b[pos]);
          if (count != 6) return bad("num_joints " + std::to_string(count) + " (the daemon needs 6)");
        }
        pos += 1;
        break;
      case Kind::F64x6:
        if (!read_doubles(f.name, 6)) return p;
        break;
      case Kind::RunId:
        if (!need(8)) return bad(std::string(f.name) + " truncated");
        p.run_id = static_cast<std::int64_t>(be(b, pos, 8));
        pos += 8;
        break;
      case Kind::Mac:
        if (!need(32)) return bad(std::string(f.name) + " truncated");
        pos += 32;
        break;
      case Kind::F64Arr:
        if (!read_doubles(f.name, count)) return p;
        break;
      case Kind::Str:
        if (!read_string(f.name)) return p;
        break;
      case Kind::StrArr:
        for (int i = 0; i < count; ++i)
          if (!read_string(f.name)) return p;
        break;
    }
  }
  if (pos != b.size()) return bad(std::to_string(b.size() - pos) + " extra bytes");
  p.structural = true;
  return p;
}

inline bool finite_all(const std::vector<double>& x) {
  for (double d : x)
    if (!std::isfinite(d)) return false;
  return true;
}

// What the daemon may accept from a well-formed message (the rules of docs/daemon.md).
inline bool content_valid(MsgType t, const Parsed& p, const SetpointLimits& lim) {
  switch (t) {
    case MsgType::Operator: {
      const std::int64_t cmd = p.ints[2], mode = p.ints[3], ctrl = p.ints[4], tracking = p.ints[5];
      if (!finite_all(p.dbls) || cmd < 0 || cmd > 5 || (tracking != 0 && tracking != 1)) return false;
      if (cmd == 1 && (mode < 0 || mode > 6)) return false;
      if (cmd == 3 && (ctrl < 0 || ctrl > 2)) return false;
      if (cmd == 2)
        for (int i = 0; i < 6; ++i)
          if (!(p.dbls[static_cast<std::size_t>(i)] >= lim.lower[i] && p.dbls[static_cast<std::size_t>(i)] <= lim.upper[i]))
            return false;
      return true;
    }
    case MsgType::Reference: {
      if (!finite_all(p.dbls) || p.ints[2] < 0 || p.ints[2] > 2) return false;
      for (int i = 0; i < 6; ++i)   // q, the first six doubles: inside the joint limits
        if (!(p.dbls[static_cast<std::size_t>(i)] >= lim.lower[i] && p.dbls[static_cast<std::size_t>(i)] <= lim.upper[i]))
          return false;
      return true;
    }
    case MsgType::Gains: {
      if (p.ints[2] < 0 || p.ints[2] > 2 || p.ints[3] < 0 || p.ints[3] > 2) return false;
      PhaseGains g;
      g.K_m1 = Eigen::Map<const Vec6>(&p.dbls[0]);
      g.K_m2 = Eigen::Map<const Vec6>(&p.dbls[6]);
      g.K_j1 = Eigen::Map<const Vec6>(&p.dbls[12]);
      g.K_j2 = Eigen::Map<const Vec6>(&p.dbls[18]);
      return check_phase_gains(static_cast<ControllerType>(p.ints[3]), g).empty();
    }
    case MsgType::JointState:   // any values: non-finite and out-of-range sensors are the Hal's faults
    case MsgType::ForceTorque:
      return true;
  }
  return false;
}

// ---- seeds ----------------------------------------------------------------------------

template <class T>
Bytes encode(const T& m) {
  Bytes b(static_cast<std::size_t>(m.getEncodedSize()));
  m.encode(b.data(), 0, static_cast<int>(b.size()));
  return b;
}

class Fuzzer {
 public:
  Fuzzer(std::uint64_t seed, SetpointLimits lim) : rng_(seed), lim_(std::move(lim)) {}

  std::mt19937_64& rng() { return rng_; }
  const SetpointLimits& limits() const { return lim_; }

  int uniform(int lo, int hi) { return std::uniform_int_distribution<int>(lo, hi)(rng_); }
  double real(double lo, double hi) { return std::uniform_real_distribution<double>(lo, hi)(rng_); }
  std::uint8_t byte() { return static_cast<std::uint8_t>(uniform(0, 255)); }

  // A valid message of type t.
  Bytes seed(MsgType t) {
    switch (t) {
      case MsgType::Operator: {
        operator_command_t m{};
        m.utime = static_cast<std::int64_t>(rng_());
        m.seq = static_cast<std::int64_t>(rng_());
        m.command = static_cast<std::int8_t>(uniform(0, 5));
        m.mode = static_cast<std::int8_t>(uniform(0, 6));
        m.controller = static_cast<std::int8_t>(uniform(0, 2));
        m.tracking = static_cast<std::int8_t>(uniform(0, 1));
        for (int i = 0; i < 6; ++i) m.setpoint[i] = real(lim_.lower[i], lim_.upper[i]);
        m.trajectory = ascii(uniform(0, 24));
        return encode(m);
      }
      case MsgType::Reference: {
        joint_reference_t m{};
        m.utime = static_cast<std::int64_t>(rng_());
        m.seq = static_cast<std::int64_t>(rng_());
        for (int i = 0; i < 6; ++i) m.q[i] = real(lim_.lower[i], lim_.upper[i]);
        for (double* v : {m.qd, m.qdd, m.q3, m.q4})
          for (int i = 0; i < 6; ++i) v[i] = real(-3.0, 3.0);
        m.phase = static_cast<std::int8_t>(uniform(0, 2));
        return encode(m);
      }
      case MsgType::Gains: {
        gains_update_t m{};
        m.utime = static_cast<std::int64_t>(rng_());
        m.seq = static_cast<std::int64_t>(rng_());
        m.phase = static_cast<std::int8_t>(uniform(0, 2));
        m.controller = static_cast<std::int8_t>(uniform(0, 2));
        for (int i = 0; i < 6; ++i) {
          m.K_m1[i] = real(1.0, 500.0);
          m.K_m2[i] = real(0.1, 50.0);
          m.K_j1[i] = m.controller == 1 ? real(-100.0, 100.0) : 0.0;
          m.K_j2[i] = m.controller == 2 ? 0.0 : real(-10.0, 10.0);
        }
        return encode(m);
      }
      case MsgType::JointState: {
        joint_state_t m{};
        m.utime = static_cast<std::int64_t>(rng_());
        m.seq = static_cast<std::int64_t>(rng_());
        m.num_joints = 6;
        for (int i = 0; i < 6; ++i) m.joint_name.push_back(ascii(uniform(0, 6)));
        for (auto* v : {&m.q, &m.qdot, &m.theta, &m.theta_dot, &m.tau})
          for (int i = 0; i < 6; ++i) v->push_back(real(-50.0, 50.0));
        return encode(m);
      }
      case MsgType::ForceTorque: {
        force_torque_t m{};
        m.utime = static_cast<std::int64_t>(rng_());
        m.seq = static_cast<std::int64_t>(rng_());
        for (int i = 0; i < 6; ++i) {
          m.left[i] = real(-500.0, 500.0);
          m.right[i] = real(-500.0, 500.0);
        }
        return encode(m);
      }
    }
    return {};
  }

  // ---- mutations ----------------------------------------------------------------------

  enum class Mutation {
    None,             // the valid seed
    BadLength,        // a string length 0, negative, INT32_MIN/MAX or past the end; num_joints != 6
    ShiftLength,      // a string length moved by a little (still inside the message)
    Truncate,         // a proper prefix
    Extend,           // 1..16 bytes appended
    NonFinite,        // NaN / +-Inf into one double
    BadCode,          // a command / mode / controller / phase code or boolean out of range
    OutOfLimits,      // an operator set-point outside the joint limits, gains that fail the check
    Int8Random,       // any value into one one-byte field
    RandomBody,       // valid fingerprint, then random bytes of random length
    BitFlips,         // 1..8 bits flipped anywhere
    Burst,            // 2..32 consecutive bytes overwritten (random, 0x00 or 0xFF)
    OtherType,        // a valid message of another inbound type
    Stacked,          // 2..3 of the above
    kCount
  };
  static const char* mutation_name(Mutation m) {
    static const char* names[] = {"none",   "bad_length", "shift_length", "truncate", "extend",
                                  "non_finite", "bad_code", "out_of_limits", "int8_random", "random_body",
                                  "bit_flips", "burst", "other_type", "stacked"};
    return names[static_cast<int>(m)];
  }
  static constexpr int kMutations = static_cast<int>(Mutation::kCount);

  // True when the mutation always makes a message the daemon must refuse (the others are
  // judged by the reference parser alone).  A non-finite sensor value is not a bad message.
  static bool always_refused(MsgType t, Mutation m) {
    switch (m) {
      case Mutation::BadLength:
      case Mutation::Truncate:
      case Mutation::Extend:
      case Mutation::BadCode:
      case Mutation::OutOfLimits:
      case Mutation::OtherType:
        return true;
      case Mutation::NonFinite:
        return t == MsgType::Operator || t == MsgType::Reference || t == MsgType::Gains;
      default:
        return false;
    }
  }

  // The reason a mutation that always breaks the message must be refused for.
  static bool reason_fits(MsgType t, Mutation m, Reject r) {
    switch (m) {
      case Mutation::BadLength: return r == Reject::kBadLength;
      case Mutation::Truncate: return r == Reject::kTruncated || r == Reject::kBadLength;   // a string cut short
      case Mutation::Extend: return r == Reject::kTrailingBytes;
      case Mutation::NonFinite: return r == Reject::kNonFinite;
      case Mutation::BadCode: return r == Reject::kBadCode;
      case Mutation::OutOfLimits: return r == (t == MsgType::Gains ? Reject::kBadGains : Reject::kOutOfLimits);
      case Mutation::OtherType: return r == Reject::kFingerprint;
      default: return true;
    }
  }

  // Whether mutation m can be applied to type t.
  static bool applies(MsgType t, Mutation m) {
    const bool strings = t == MsgType::Operator || t == MsgType::JointState;
    switch (m) {
      case Mutation::BadLength: return strings;
      case Mutation::ShiftLength: return strings;
      case Mutation::BadCode: return t == MsgType::Operator || t == MsgType::Reference || t == MsgType::Gains;
      case Mutation::OutOfLimits: return t == MsgType::Operator || t == MsgType::Gains;
      case Mutation::Int8Random: return t != MsgType::ForceTorque;
      default: return true;
    }
  }

  Mutation pick(MsgType t) {
    for (;;) {
      const auto m = static_cast<Mutation>(uniform(0, kMutations - 1));
      if (applies(t, m)) return m;
    }
  }

  // Applies m to a valid message b of type t.
  void mutate(MsgType t, Bytes& b, Mutation m) {
    const Parsed p = parse(t, b);   // a seed: every slot known
    switch (m) {
      case Mutation::None: break;
      case Mutation::BadLength: bad_length(t, b, p); break;
      case Mutation::ShiftLength: {
        const Slot s = pick_slot(p, Kind::Str);
        const auto len = static_cast<std::int32_t>(be(b, s.offset, 4));
        const std::int32_t nl = std::max<std::int32_t>(1, len + (uniform(0, 1) ? 1 : -1) * uniform(1, 3));
        put(b, s.offset, static_cast<std::uint32_t>(nl), 4);
        break;
      }
      case Mutation::Truncate: b.resize(static_cast<std::size_t>(uniform(0, static_cast<int>(b.size()) - 1))); break;
      case Mutation::Extend:
        for (int i = uniform(1, 16); i > 0; --i) b.push_back(byte());
        break;
      case Mutation::NonFinite: {
        const double v[] = {std::numeric_limits<double>::quiet_NaN(), std::numeric_limits<double>::infinity(),
                            -std::numeric_limits<double>::infinity(), -std::numeric_limits<double>::quiet_NaN()};
        put_double(b, pick_slot(p, Kind::F64x6).offset, v[uniform(0, 3)]);
        break;
      }
      case Mutation::BadCode: bad_code(t, b, p); break;
      case Mutation::OutOfLimits: out_of_limits(t, b, p); break;
      case Mutation::Int8Random: {
        std::vector<Slot> one;
        for (const Slot& s : p.slots)
          if (s.kind == Kind::I8 || s.kind == Kind::Bool || s.kind == Kind::Count) one.push_back(s);
        b[one[static_cast<std::size_t>(uniform(0, static_cast<int>(one.size()) - 1))].offset] = byte();
        break;
      }
      case Mutation::RandomBody: {
        const int n = uniform(0, static_cast<int>(b.size()) + 16);
        b.resize(8);
        for (int i = 0; i < n; ++i) b.push_back(byte());
        break;
      }
      case Mutation::BitFlips:
        for (int i = uniform(1, 8); i > 0; --i) {
          const auto at = static_cast<std::size_t>(uniform(0, static_cast<int>(b.size()) - 1));
          b[at] = static_cast<std::uint8_t>(b[at] ^ (1u << uniform(0, 7)));
        }
        break;
      case Mutation::Burst: {
        const int len = std::min<int>(uniform(2, 32), static_cast<int>(b.size()));
        const auto at = static_cast<std::size_t>(uniform(0, static_cast<int>(b.size()) - len));
        const int style = uniform(0, 2);
        for (std::size_t i = 0; i < static_cast<std::size_t>(len); ++i)
          b[at + i] = style == 0 ? byte() : (style == 1 ? 0x00 : 0xFF);
        break;
      }
      case Mutation::OtherType: {
        MsgType o = t;
        while (o == t) o = kAllTypes[uniform(0, 4)];
        b = seed(o);
        break;
      }
      case Mutation::Stacked:
        for (int i = uniform(2, 3); i > 0; --i) {
          Mutation k = Mutation::Stacked;
          while (k == Mutation::Stacked || k == Mutation::None) k = pick(t);
          if (!parse(t, b).structural) {   // structure-aware mutations need a well-formed base
            if (k == Mutation::BadLength || k == Mutation::ShiftLength || k == Mutation::NonFinite ||
                k == Mutation::BadCode || k == Mutation::OutOfLimits || k == Mutation::Int8Random)
              k = Mutation::BitFlips;
            if (b.empty()) k = Mutation::Extend;
          }
          mutate(t, b, k);
        }
        break;
      case Mutation::kCount: break;
    }
  }

 private:
  std::string ascii(int n) {
    std::string s;
    for (int i = 0; i < n; ++i) s.push_back(static_cast<char>(uniform(0x20, 0x7e)));
    return s;
  }
  static void put(Bytes& b, std::size_t at, std::uint64_t v, int n) {
    for (int i = n - 1; i >= 0; --i, v >>= 8) b[at + static_cast<std::size_t>(i)] = static_cast<std::uint8_t>(v & 0xFF);
  }
  static void put_double(Bytes& b, std::size_t at, double d) {
    std::uint64_t u;
    std::memcpy(&u, &d, 8);
    put(b, at, u, 8);
  }
  Slot pick_slot(const Parsed& p, Kind k) {
    std::vector<Slot> s;
    for (const Slot& x : p.slots)
      if (x.kind == k) s.push_back(x);
    return s[static_cast<std::size_t>(uniform(0, static_cast<int>(s.size()) - 1))];
  }
  Slot slot_at(const Parsed& p, Kind k, int nth) {
    for (const Slot& x : p.slots)
      if (x.kind == k && nth-- == 0) return x;
    return p.slots.front();
  }
  void bad_length(MsgType t, Bytes& b, const Parsed& p) {
    if (t == MsgType::JointState && uniform(0, 2) == 0) {   // the count
      const std::int8_t v[] = {0, -1, -128, 127, 5, 7, static_cast<std::int8_t>(uniform(8, 126))};
      b[slot_at(p, Kind::Count, 0).offset] = static_cast<std::uint8_t>(v[uniform(0, 6)]);
      return;
    }
    const Slot s = pick_slot(p, Kind::Str);
    const auto room = static_cast<std::int64_t>(b.size() - s.offset - 4);
    const std::int64_t v[] = {0, -1, -2, std::numeric_limits<std::int32_t>::min(), std::numeric_limits<std::int32_t>::max(),
                              -static_cast<std::int64_t>(uniform(3, 1 << 30)), room + uniform(1, 1000)};
    put(b, s.offset, static_cast<std::uint32_t>(static_cast<std::int32_t>(v[uniform(0, 6)])), 4);
  }
  void bad_code(MsgType t, Bytes& b, const Parsed& p) {
    auto outside = [&](int lo, int hi) {
      const int v[] = {-128, -1, hi + 1, 127, uniform(hi + 1, 127), uniform(-128, lo - 1)};
      return static_cast<std::uint8_t>(static_cast<std::int8_t>(v[uniform(0, 5)]));
    };
    if (t == MsgType::Operator) {
      const std::size_t cmd = slot_at(p, Kind::I8, 0).offset;
      switch (uniform(0, 3)) {
        case 0: b[cmd] = outside(0, 5); break;
        case 1: b[cmd] = 1; b[slot_at(p, Kind::I8, 1).offset] = outside(0, 6); break;   // SET_MODE, bad mode
        case 2: b[cmd] = 3; b[slot_at(p, Kind::I8, 2).offset] = outside(0, 2); break;   // SET_CONTROLLER
        default: b[slot_at(p, Kind::Bool, 0).offset] = static_cast<std::uint8_t>(uniform(2, 255)); break;
      }
    } else if (t == MsgType::Reference) {
      b[slot_at(p, Kind::I8, 0).offset] = outside(0, 2);
    } else {
      b[slot_at(p, Kind::I8, uniform(0, 1)).offset] = outside(0, 2);
    }
  }
  void out_of_limits(MsgType t, Bytes& b, const Parsed& p) {
    if (t == MsgType::Operator) {
      b[slot_at(p, Kind::I8, 0).offset] = 2;   // CMD_SET_SETPOINT
      const int i = uniform(0, 5);
      const double span = lim_.upper[i] - lim_.lower[i];
      const double x = uniform(0, 1) ? lim_.upper[i] + real(1e-9, 1.0) * span : lim_.lower[i] - real(1e-9, 1.0) * span;
      put_double(b, slot_at(p, Kind::F64x6, i).offset, x);
    } else {   // gains: K_m1 or K_m2 not > 0, or a gain the controller does not use
      const int ctrl = static_cast<int>(p.ints[3]);
      const int which = uniform(0, 2);
      const int i = uniform(0, 5);
      if (which < 2 || ctrl == 1) {
        put_double(b, slot_at(p, Kind::F64x6, (which == 1 ? 6 : 0) + i).offset, uniform(0, 1) ? 0.0 : -real(0.0, 100.0));
      } else {
        const int gain = ctrl == 0 ? 12 : (uniform(0, 1) ? 12 : 18);   // K_j1 for A; K_j1 or K_j2 for C
        put_double(b, slot_at(p, Kind::F64x6, gain + i).offset, real(0.5, 5.0));
      }
    }
  }

  std::mt19937_64 rng_;
  SetpointLimits lim_;
};

// ---- the judgement --------------------------------------------------------------------

struct Outcome {
  Verdict verdict;
  bool structural = false;   // the reference parser: well formed
  bool valid = false;        // well formed and its content acceptable
  bool same_values = true;   // accepted: the decoder's output equals the reference's fields
};

inline bool same_bits(double a, double b) { return std::memcmp(&a, &b, sizeof a) == 0; }
inline bool same6(const Vec6& v, const std::vector<double>& d, std::size_t from) {
  for (int i = 0; i < 6; ++i)
    if (!same_bits(v[i], d[from + static_cast<std::size_t>(i)])) return false;
  return true;
}

// The structural reasons: what a message that is not well formed must be refused for.
inline bool is_structural(Reject r) {
  return r == Reject::kTruncated || r == Reject::kFingerprint || r == Reject::kBadLength || r == Reject::kBadString ||
         r == Reject::kTrailingBytes;
}

inline Outcome judge(MsgType t, const Bytes& b, const SetpointLimits& lim) {
  Outcome o;
  const Parsed p = parse(t, b);
  o.structural = p.structural;
  const bool command = t == MsgType::Operator || t == MsgType::Reference || t == MsgType::Gains;
  // A command for another run is refused whatever it holds (the rig's daemon is run 0).
  o.valid = p.structural && (!command || p.run_id == 0) && content_valid(t, p, lim);
  const daemon::Origin origin;   // run 0, no key: what the fuzz rig's IoThread has
  daemon::InboundMsg in;
  SensorFrame f;
  std::int64_t ft_seq = 0;
  const void* data = b.empty() ? nullptr : b.data();
  switch (t) {
    case MsgType::Operator:
      o.verdict = daemon::with_origin(daemon::decode_operator(data, b.size(), lim, in), data, b.size(), origin);
      if (o.verdict.ok())
        o.same_values = in.kind == daemon::InboundMsg::kOperator && in.utime == p.ints[0] && in.seq == p.ints[1] &&
                        in.command == p.ints[2] && in.mode == p.ints[3] && in.controller == p.ints[4] &&
                        in.tracking == (p.ints[5] == 1) && same6(in.setpoint, p.dbls, 0);
      break;
    case MsgType::Reference:
      o.verdict = daemon::with_origin(daemon::decode_reference(data, b.size(), lim, in), data, b.size(), origin);
      if (o.verdict.ok())
        o.same_values = in.kind == daemon::InboundMsg::kReference && in.utime == p.ints[0] && in.seq == p.ints[1] &&
                        same6(in.reference.q, p.dbls, 0) && same6(in.reference.qd, p.dbls, 6) &&
                        same6(in.reference.qdd, p.dbls, 12) && same6(in.reference.q3, p.dbls, 18) &&
                        same6(in.reference.q4, p.dbls, 24) && in.phase == p.ints[2];
      break;
    case MsgType::Gains:
      o.verdict = daemon::with_origin(daemon::decode_gains(data, b.size(), in), data, b.size(), origin);
      if (o.verdict.ok())
        o.same_values = in.kind == daemon::InboundMsg::kGains && in.utime == p.ints[0] && in.seq == p.ints[1] &&
                        in.gains_phase == p.ints[2] && in.gains_controller == p.ints[3] && same6(in.gains.K_m1, p.dbls, 0) &&
                        same6(in.gains.K_m2, p.dbls, 6) && same6(in.gains.K_j1, p.dbls, 12) &&
                        same6(in.gains.K_j2, p.dbls, 18);
      break;
    case MsgType::JointState: {
      const SensorFrame before = f;
      o.verdict = daemon::decode_joint_state(data, b.size(), f);
      if (o.verdict.ok())
        o.same_values = f.utime == p.ints[0] && f.seq == p.ints[1] && same6(f.q, p.dbls, 0) && same6(f.qdot, p.dbls, 6) &&
                        same6(f.theta, p.dbls, 12) && same6(f.theta_dot, p.dbls, 18) && same6(f.tau, p.dbls, 24);
      else   // a refused frame leaves the frame alone
        o.same_values = f.seq == before.seq && f.q == before.q && f.tau == before.tau;
      break;
    }
    case MsgType::ForceTorque:
      o.verdict = daemon::decode_force_torque(data, b.size(), f, ft_seq);
      if (o.verdict.ok())
        o.same_values = ft_seq == p.ints[1] && same6(f.ft_left, p.dbls, 0) && same6(f.ft_right, p.dbls, 6);
      break;
  }
  return o;
}

}  // namespace coman::fuzz
