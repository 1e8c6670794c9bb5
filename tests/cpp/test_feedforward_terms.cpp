// The feed-forward as named terms (coman/core/feedforward.hpp): the parts add up to the
// exact feed-forward of eqs. (C1)-(C2), "gravity" is the set-point law of eq. (10)/(14)
// whatever the reference's rates, "none" is no feed-forward at all, the motor term is
// exactly (J thdd_d + D thd_d) / K_VT, and the names parse and print back.
#include <gtest/gtest.h>

#include <random>

#include "coman/core/controller.hpp"
#include "test_support.hpp"

using namespace coman;

namespace {

const FlexibleJointModel& model(Phase p) { return coman::test::stock_models()->model(p); }

// A moving reference with every derivative non-zero (equal legs in double support).
JointReference moving(Phase p, std::mt19937_64& rng) {
  std::uniform_real_distribution<double> u(-0.4, 0.4), r(-2.0, 2.0);
  JointReference ref;
  for (int i = 0; i < 6; ++i) {
    ref.q[i] = u(rng);
    ref.qd[i] = r(rng);
    ref.qdd[i] = 5 * r(rng);
    ref.q3[i] = 50 * r(rng);
    ref.q4[i] = 500 * r(rng);
  }
  ref.q[kLK] = std::abs(ref.q[kLK]);
  ref.q[kRK] = std::abs(ref.q[kRK]);
  if (p == Phase::DS)
    for (int i = 0; i < 3; ++i) {
      ref.q[5 - i] = ref.q[i];
      ref.qd[5 - i] = ref.qd[i];
      ref.qdd[5 - i] = ref.qdd[i];
      ref.q3[5 - i] = ref.q3[i];
      ref.q4[5 - i] = ref.q4[i];
    }
  return ref;
}

MotorReference of(const FlexibleJointModel& fm, const JointReference& r, unsigned terms) {
  MotorReference m;
  motor_reference(fm, r, terms, m);
  return m;
}

}  // namespace

TEST(FeedForwardTerms, PartsAddUpToTheExactFeedForward) {
  std::mt19937_64 rng(11);
  for (Phase p : {Phase::DS, Phase::LSS, Phase::RSS}) {
    const FlexibleJointModel& fm = model(p);
    for (int k = 0; k < 20; ++k) {
      const JointReference r = moving(p, rng);
      const MotorReference exact = of(fm, r, kFfExact);
      const Vec6 Sq = fm.S * exact.q_link;
      // Spring deflection and its rates: one link-equation term at a time (with rates).
      Vec6 defl = Vec6::Zero(), rate = Vec6::Zero(), acc = Vec6::Zero();
      for (unsigned t : {kFfGravity, kFfCoriolis, kFfInertia, kFfFriction}) {
        const MotorReference m = of(fm, r, t | kFfRates);
        defl += m.theta - Sq;
        rate += m.theta_dot - fm.S * to_model_coordinates(fm, r.qd);
        acc += m.theta_ddot - fm.S * to_model_coordinates(fm, r.qdd);
      }
      const double scale = 1.0 + exact.theta.cwiseAbs().maxCoeff();
      EXPECT_LT((Sq + defl - exact.theta).cwiseAbs().maxCoeff(), 1e-12 * scale) << phase_name(p);
      EXPECT_LT((fm.S * to_model_coordinates(fm, r.qd) + rate - exact.theta_dot).cwiseAbs().maxCoeff(),
                1e-10 * (1.0 + exact.theta_dot.cwiseAbs().maxCoeff())) << phase_name(p);
      EXPECT_LT((fm.S * to_model_coordinates(fm, r.qdd) + acc - exact.theta_ddot).cwiseAbs().maxCoeff(),
                1e-9 * (1.0 + exact.theta_ddot.cwiseAbs().maxCoeff())) << phase_name(p);
      // The motor term is the rest of V_mff.
      const MotorReference no_motor = of(fm, r, kFfExact & ~kFfMotor);
      const Vec6 motor = (fm.J.cwiseProduct(exact.theta_ddot) + fm.D.cwiseProduct(exact.theta_dot))
                             .cwiseQuotient(fm.KVT);
      EXPECT_LT((exact.v_ff - no_motor.v_ff - motor).cwiseAbs().maxCoeff(),
                1e-9 * (1.0 + exact.v_ff.cwiseAbs().maxCoeff())) << phase_name(p);
      EXPECT_EQ(no_motor.theta, exact.theta);
      // ... in two parts: J thdd_d (motor inertia) and D thd_d (motor damping, the back-EMF).
      const MotorReference j_only = of(fm, r, (kFfExact & ~kFfMotor) | kFfMotorInertia);
      const MotorReference d_only = of(fm, r, (kFfExact & ~kFfMotor) | kFfMotorDamping);
      EXPECT_LT((j_only.v_ff - no_motor.v_ff - fm.J.cwiseProduct(exact.theta_ddot).cwiseQuotient(fm.KVT))
                    .cwiseAbs().maxCoeff(), 1e-9 * (1.0 + exact.v_ff.cwiseAbs().maxCoeff())) << phase_name(p);
      EXPECT_LT((d_only.v_ff - no_motor.v_ff - fm.D.cwiseProduct(exact.theta_dot).cwiseQuotient(fm.KVT))
                    .cwiseAbs().maxCoeff(), 1e-9 * (1.0 + exact.v_ff.cwiseAbs().maxCoeff())) << phase_name(p);
      // The bool interface is the exact and the gravity-only variant, bit for bit.
      MotorReference b;
      motor_reference(fm, r, true, b);
      EXPECT_EQ(b.theta, exact.theta);
      EXPECT_EQ(b.v_ff, exact.v_ff);
      motor_reference(fm, r, false, b);
      const MotorReference g = of(fm, r, kFfGravityOnly);
      EXPECT_EQ(b.theta, g.theta);
      EXPECT_EQ(b.v_ff, g.v_ff);
    }
  }
}

TEST(FeedForwardTerms, GravityIgnoresTheRatesAndNoneIsNothing) {
  std::mt19937_64 rng(12);
  for (Phase p : {Phase::DS, Phase::RSS}) {
    const FlexibleJointModel& fm = model(p);
    const JointReference r = moving(p, rng);
    const MotorReference g = of(fm, r, kFfGravityOnly), at_rest = of(fm, JointReference::setpoint(r.q), kFfGravityOnly);
    EXPECT_EQ(g.theta, at_rest.theta);
    EXPECT_EQ(g.v_ff, at_rest.v_ff);
    EXPECT_EQ(g.theta_dot, Vec6::Zero());
    const MotorReference n = of(fm, r, kFfNone);
    EXPECT_LT((n.theta - fm.S * n.q_link).cwiseAbs().maxCoeff(), 1e-15);
    EXPECT_EQ(n.v_ff, Vec6::Zero());
    EXPECT_EQ(n.theta_dot, Vec6::Zero());
    // The controller's velocity reference follows the rates term: with "none" and a moving
    // reference the link and motor damping act toward rest.
    PhaseGains k;
    k.K_m1.setConstant(30.0);
    k.K_m2.setConstant(1.0);
    k.K_j2.setConstant(1.0);
    GravityCompensationController c(fm, ControllerType::A, k, true, Saturation{Vec6::Constant(1e6)});
    c.set_feedforward(kFfNone);
    SensorFrame s;
    s.q = r.q;
    s.theta = fm.S * n.q_link;
    ControlOutput out;
    c.compute(s, r, out);
    EXPECT_LT(out.volts.cwiseAbs().maxCoeff(), 1e-12);   // at the reference, at rest: 0 V
    EXPECT_FALSE(c.tracking());
    c.set_tracking(true);
    EXPECT_EQ(c.feedforward(), kFfExact);
  }
}

TEST(FeedForwardTerms, NamesParseAndPrintBack) {
  for (const char* name : {"exact", "gravity", "none", "gravity+rates", "gravity+inertia+motor+rates",
                           "coriolis+friction", "gravity+motor-damping+rates", "motor-inertia"}) {
    unsigned t = 0;
    std::string why;
    ASSERT_TRUE(parse_feedforward(name, t, why)) << name << ": " << why;
    unsigned back = 0;
    ASSERT_TRUE(parse_feedforward(feedforward_name(t), back, why)) << feedforward_name(t);
    EXPECT_EQ(back, t) << name;
  }
  unsigned t = 0;
  std::string why;
  ASSERT_TRUE(parse_feedforward("gravity+coriolis+inertia+friction+motor+rates", t, why));
  EXPECT_EQ(t, kFfExact);
  EXPECT_EQ(feedforward_name(t), "exact");
  ASSERT_TRUE(parse_feedforward("gravity+motor-inertia+motor-damping+rates", t, why));
  EXPECT_EQ(feedforward_name(t), "gravity+motor+rates");
  EXPECT_FALSE(parse_feedforward("gravity+spring", t, why));
  EXPECT_NE(why.find("'spring' unknown"), std::string::npos) << why;
  EXPECT_NE(why.find("exact, gravity, none"), std::string::npos) << why;
  EXPECT_FALSE(parse_feedforward("", t, why));
  EXPECT_FALSE(parse_feedforward("gravity+", t, why));
}
