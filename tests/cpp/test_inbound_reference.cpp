// A streamed reference is a command like a set-point: its positions must lie inside the URDF
// joint limits (the same bounds the operator set-point is checked against), or it is refused
// with out_of_limits and the field named -- otherwise a reference stream could drive a joint
// into its stop that the set-point path would refuse.
#include <gtest/gtest.h>

#include "coman/joint_reference_t.hpp"
#include "inbound.hpp"
#include "inbound_fuzz.hpp"
#include "test_support.hpp"

using namespace coman;
using namespace coman::daemon;

namespace {
SetpointLimits limits() {
  const auto& r = coman::test::stock_models()->lss.rigid;
  return SetpointLimits{r.lower, r.upper};
}
Verdict ref(const joint_reference_t& m, InboundMsg& in) {
  const fuzz::Bytes b = fuzz::encode(m);
  return decode_reference(b.data(), b.size(), limits(), in);
}
}  // namespace

TEST(InboundReference, PositionsInsideTheJointLimitsAreTaken) {
  joint_reference_t m{};
  const SetpointLimits l = limits();
  for (int i = 0; i < 6; ++i) m.q[i] = 0.5 * (l.lower[i] + l.upper[i]);
  InboundMsg in;
  const Verdict v = ref(m, in);
  EXPECT_TRUE(v.ok()) << v.why;
  EXPECT_EQ(in.kind, InboundMsg::kReference);
  EXPECT_DOUBLE_EQ(in.reference.q[3], m.q[3]);
}

TEST(InboundReference, APositionPastItsJointLimitIsRefusedAndNamed) {
  const SetpointLimits l = limits();
  for (int i = 0; i < 6; ++i) {
    for (double beyond : {l.upper[i] + 1e-3, l.lower[i] - 1e-3}) {
      joint_reference_t m{};
      for (int j = 0; j < 6; ++j) m.q[j] = 0.5 * (l.lower[j] + l.upper[j]);
      m.q[i] = beyond;
      InboundMsg in;
      in.kind = InboundMsg::kOperator;   // untouched when refused
      const Verdict v = ref(m, in);
      EXPECT_EQ(v.reason, Reject::kOutOfLimits) << "drive " << i << " at " << beyond;
      EXPECT_NE(v.why.find("joint_reference_t.q[" + std::to_string(i) + "]"), std::string::npos) << v.why;
      EXPECT_EQ(in.kind, InboundMsg::kOperator);
    }
  }
}
