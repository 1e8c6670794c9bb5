// Commands only from where they belong: a command for another run is refused (a second
// experiment or a replayed log on the same multicast group cannot drive the robot), and
// with a key only a command whose HMAC-SHA256 verifies is taken.
#include <gtest/gtest.h>

#include <vector>

#include "coman/operator_command_t.hpp"
#include "coman/gains_update_t.hpp"
#include "hmac_sha256.hpp"
#include "inbound.hpp"
#include "inbound_fuzz.hpp"
#include "test_support.hpp"

using namespace coman;
using namespace coman::daemon;

namespace {
using coman::fuzz::Bytes;
using coman::fuzz::encode;
// Signs an encoded command in place: HMAC over the message with its mac (last 32 bytes) zeroed.
void sign(Bytes& b, const std::vector<std::uint8_t>& key) {
  std::fill(b.end() - 32, b.end(), 0);
  const Sha256Digest d = hmac_sha256(key.data(), key.size(), b.data(), b.size());
  std::copy(d.begin(), d.end(), b.end() - 32);
}
SetpointLimits limits() {
  const auto& r = coman::test::stock_models()->lss.rigid;
  return SetpointLimits{r.lower, r.upper};
}
Verdict op(const Bytes& b, const Origin& o) {
  InboundMsg in;
  return with_origin(decode_operator(b.data(), b.size(), limits(), in), b.data(), b.size(), o);
}
}  // namespace

TEST(InboundOrigin, OnlyThisRunsCommandsAreTaken) {
  Origin o;
  o.run_id = 123456789;
  operator_command_t m{};
  m.command = operator_command_t::CMD_HEARTBEAT;
  m.run_id = o.run_id;
  EXPECT_TRUE(op(encode(m), o).ok());
  m.run_id = 987654321;   // another experiment's daemon, or a replayed log
  const Verdict v = op(encode(m), o);
  EXPECT_EQ(v.reason, Reject::kWrongRun);
  EXPECT_NE(v.why.find("987654321"), std::string::npos) << v.why;
  // Another run's command that is also malformed in its content is still "not ours".
  m.command = 99;
  EXPECT_EQ(op(encode(m), o).reason, Reject::kWrongRun);
  m.run_id = o.run_id;
  EXPECT_EQ(op(encode(m), o).reason, Reject::kBadCode);
  // Gains: the same rule (and such a request is not acknowledged: io_thread.cpp).
  gains_update_t g{};
  g.run_id = 5;
  InboundMsg in;
  const Bytes gb = encode(g);
  EXPECT_EQ(with_origin(decode_gains(gb.data(), gb.size(), in), gb.data(), gb.size(), o).reason, Reject::kWrongRun);
}

TEST(InboundOrigin, WithAKeyOnlySignedCommandsAreTaken) {
  Origin o;
  o.run_id = 42;
  const std::string k = "a shared key of 32 bytes, test!!";
  o.key.assign(k.begin(), k.end());
  operator_command_t m{};
  m.command = operator_command_t::CMD_SET_MODE;
  m.mode = operator_command_t::MODE_HOLD;
  m.run_id = 42;
  Bytes b = encode(m);
  EXPECT_EQ(op(b, o).reason, Reject::kBadMac);          // unsigned
  sign(b, o.key);
  EXPECT_TRUE(op(b, o).ok());                           // signed with the key
  Bytes tampered = b;
  tampered[8 + 8 + 8 + 8 + 1] = operator_command_t::MODE_WALK;   // the mode byte changed in flight
  EXPECT_EQ(op(tampered, o).reason, Reject::kBadMac);
  Bytes other = encode(m);
  const std::vector<std::uint8_t> wrong_key(32, 7);
  sign(other, wrong_key);
  EXPECT_EQ(op(other, o).reason, Reject::kBadMac);      // signed with another key
}
