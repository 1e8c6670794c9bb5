// The paper's controllers on the nonlinear flexible-joint models (eqs. 1-4):
// convergence to (q_d, theta_d) of eq. (10)/(14); the Lyapunov function (B6) never
// increases along PDD trajectories; u_gc holds the robot still at q_d; the tracking
// feed-forward (C1-C2) cuts the error on a slow sinusoid; saturation and NaN handling;
// no allocation in compute().
#include <gtest/gtest.h>

#include <atomic>
#include <cstdio>
#include <cstdlib>
#include <new>

#include "closed_loop_sim.hpp"
#include "coman/core/gains.hpp"
#include "test_support.hpp"

#include "alloc_counter.hpp"

using namespace coman;
using coman::test::ClosedLoopSim;
using coman::test::FlexState;

namespace {

const GainSet& gains() {
  static GainSet g = load_gains(coman::test::source_path("config/gains.yaml"));
  return g;
}

const FlexibleJointModel& model(Phase p) { return coman::test::stock_models()->model(p); }

// A set-point inside the limits; equal legs in double support.
Vec6 setpoint(Phase p, std::mt19937_64& rng) {
  std::uniform_real_distribution<double> u(-0.3, 0.3);
  Vec6 q;
  for (int i = 0; i < 6; ++i) q[i] = u(rng);
  q[kLK] = std::abs(q[kLK]);   // knees flexed (limit -10 deg)
  q[kRK] = std::abs(q[kRK]);
  if (p == Phase::DS)
    for (int i = 0; i < 3; ++i) q[5 - i] = q[i];
  return q;
}

FlexState rest_at(const FlexibleJointModel& fm, const Vec6& q_drive) {
  MotorReference mr;
  motor_reference(fm, JointReference::setpoint(q_drive), false, mr);
  return {mr.q_link, VecN::Zero(fm.nq()), mr.theta, Vec6::Zero()};
}

struct Case {
  Phase phase;
  ControllerType type;
};

class EachController : public ::testing::TestWithParam<Case> {};

TEST_P(EachController, ConvergesToSetpointAndMotorEquilibrium) {
  const auto [phase, type] = GetParam();
  const FlexibleJointModel& fm = model(phase);
  std::mt19937_64 rng(static_cast<unsigned>(phase) * 10 + static_cast<unsigned>(type));
  for (int trial = 0; trial < 3; ++trial) {
    const Vec6 qd = setpoint(phase, rng);
    GravityCompensationController c(fm, type, gains().get(phase, type), false, Saturation{});
    ClosedLoopSim sim(fm, c, [&](double) { return JointReference::setpoint(qd); }, 1e-3, true);
    FlexState s = rest_at(fm, Vec6::Zero());   // start at rest at the stance
    double t = 0;
    while (t < 8.0) sim.step(s, t);
    MotorReference mr;
    motor_reference(fm, JointReference::setpoint(qd), false, mr);
    EXPECT_LT((s.q - mr.q_link).cwiseAbs().maxCoeff(), 1e-4) << "trial " << trial;
    EXPECT_LT((s.th - mr.theta).cwiseAbs().maxCoeff(), 1e-4) << "trial " << trial;
    EXPECT_LT(s.v.norm() + s.thd.norm(), 1e-3);
    EXPECT_LE(sim.max_abs_volts(), 24.0);
  }
}

TEST_P(EachController, GravityCompensationHoldsTheRobotStill) {
  const auto [phase, type] = GetParam();
  const FlexibleJointModel& fm = model(phase);
  std::mt19937_64 rng(99);
  const Vec6 qd = setpoint(phase, rng);
  GravityCompensationController c(fm, type, gains().get(phase, type), false, Saturation{});
  ClosedLoopSim sim(fm, c, [&](double) { return JointReference::setpoint(qd); }, 1e-3, true);
  FlexState s = rest_at(fm, qd);
  const FlexState s0 = s;
  double t = 0;
  while (t < 2.0) sim.step(s, t);
  EXPECT_LT((s.q - s0.q).cwiseAbs().maxCoeff(), 1e-10);
  EXPECT_LT((s.th - s0.th).cwiseAbs().maxCoeff(), 1e-10);
  EXPECT_LT(s.v.cwiseAbs().maxCoeff() + s.thd.cwiseAbs().maxCoeff(), 1e-9);
  // u_gc of eq. (8)/(12) is what the law outputs at the equilibrium.
  EXPECT_LT((sim.last().volts - c.gravity_compensation(qd) -
             effective_gains(type, gains().get(phase, type)).K_m1.cwiseProduct(fm.S * s0.q - s0.th))
                .cwiseAbs().maxCoeff(), 1e-9);
}

std::vector<Case> all_cases() {
  std::vector<Case> v;
  for (Phase p : {Phase::DS, Phase::LSS, Phase::RSS})
    for (ControllerType t : {ControllerType::A, ControllerType::B, ControllerType::C}) v.push_back({p, t});
  return v;
}

INSTANTIATE_TEST_SUITE_P(All, EachController, ::testing::ValuesIn(all_cases()), [](const auto& info) {
  return std::string(phase_name(info.param.phase)) + "_" + controller_name(info.param.type);
});

// Lyapunov function of eq. (B6): V = 1/2 qF' blkdiag(M, J) qF + W (eq. B3).
double lyapunov(const FlexibleJointModel& fm, PlanarData& d, const FlexState& s, const Vec6& K_m1,
                const MotorReference& mr) {
  const int n = fm.nq();
  VecF qE(fm.nx()), qFd(fm.nx());
  qE << s.q - mr.q_link, s.th - mr.theta;
  qFd << s.v, s.thd;
  const MatF T = stiffness_matrix(fm, K_m1);
  const MatF Mf = flexible_inertia(fm, d, s.q);
  const VecN tgd = gravity_torque(fm.rigid, d, mr.q_link);
  const double W = 0.5 * qE.dot(T * qE) + potential_energy(fm.rigid, d, s.q) -
                   potential_energy(fm.rigid, d, mr.q_link) + qE.head(n).dot(tgd);
  return 0.5 * qFd.dot(Mf * qFd) + W;
}

TEST(Lyapunov, NonIncreasingAlongPddTrajectories) {
  for (Phase phase : {Phase::DS, Phase::LSS}) {
    const FlexibleJointModel& fm = model(phase);
    std::mt19937_64 rng(5);
    const Vec6 qd = setpoint(phase, rng);
    const PhaseGains& g = gains().get(phase, ControllerType::A);
    // The proof is for the continuous, unsaturated law.
    GravityCompensationController c(fm, ControllerType::A, g, false, Saturation{Vec6::Constant(1e9)});
    ClosedLoopSim sim(fm, c, [&](double) { return JointReference::setpoint(qd); }, 2e-4, false);
    MotorReference mr;
    motor_reference(fm, JointReference::setpoint(qd), false, mr);
    FlexState s = rest_at(fm, Vec6::Zero());
    s.v = coman::test::random_v(fm.nq(), rng, 0.5);
    PlanarData d(fm.rigid);
    double t = 0, v_prev = lyapunov(fm, d, s, g.K_m1, mr);
    const double v0 = v_prev;
    int increases = 0;
    while (t < 3.0) {
      sim.step(s, t);
      const double v = lyapunov(fm, d, s, g.K_m1, mr);
      if (v > v_prev + 1e-9 * v0) ++increases;
      v_prev = v;
    }
    EXPECT_EQ(increases, 0) << phase_name(phase);
    EXPECT_LT(v_prev, 0.05 * v0) << phase_name(phase);   // and it really decays
  }
}

TEST(Feedforward, TrackingErrorFarBelowFeedbackOnly) {
  for (Phase phase : {Phase::DS, Phase::RSS}) {
    for (ControllerType type : {ControllerType::A, ControllerType::B, ControllerType::C}) {
      const FlexibleJointModel& fm = model(phase);
      const double A = 0.1, w = 2 * M_PI * 0.3;   // 0.1 rad at 0.3 Hz, knees around 0.2 rad
      Vec6 offset = Vec6::Zero();
      offset[kLK] = offset[kRK] = 0.2;
      auto ref = [&](double t) {
        JointReference r;
        const double s = std::sin(w * t), co = std::cos(w * t);
        r.q = offset + Vec6::Constant(A * s);
        r.qd = Vec6::Constant(A * w * co);
        r.qdd = Vec6::Constant(-A * w * w * s);
        r.q3 = Vec6::Constant(-A * w * w * w * co);
        r.q4 = Vec6::Constant(A * w * w * w * w * s);
        return r;
      };
      double err[2];
      for (int ff = 0; ff < 2; ++ff) {
        GravityCompensationController c(fm, type, gains().get(phase, type), ff == 1, Saturation{});
        ClosedLoopSim sim(fm, c, ref, 1e-3, true);
        FlexState s = rest_at(fm, ref(0).q);
        s.v = coman::test::to_model(fm, ref(0).qd);
        double t = 0, sum = 0;
        int n = 0;
        while (t < 10.0) {
          sim.step(s, t);
          if (t > 3.0) {   // after the transient
            sum += (s.q - coman::test::to_model(fm, ref(t).q)).squaredNorm();
            ++n;
          }
        }
        err[ff] = std::sqrt(sum / n);
      }
      std::printf("[%s %s] RMS tracking error: feedback only %.3e rad, with feed-forward %.3e rad, "
                  "ratio %.4f\n", phase_name(phase), controller_name(type), err[0], err[1], err[1] / err[0]);
      EXPECT_LT(err[1], 0.05 * err[0]);
    }
  }
}

TEST(Safety, SaturationNeverExceeded) {
  const FlexibleJointModel& fm = model(Phase::RSS);
  GravityCompensationController c(fm, ControllerType::B, gains().get(Phase::RSS, ControllerType::B),
                                  true, Saturation{Vec6::Constant(24.0)});
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> big(-100.0, 100.0);
  ControlOutput out;
  int clipped = 0;
  for (int k = 0; k < 2000; ++k) {
    SensorFrame s;
    JointReference r;
    for (int i = 0; i < 6; ++i) {
      s.q[i] = big(rng); s.qdot[i] = big(rng); s.theta[i] = big(rng); s.theta_dot[i] = big(rng);
      r.q[i] = big(rng) * 0.01; r.qd[i] = big(rng); r.qdd[i] = big(rng);
    }
    c.compute(s, r, out);
    EXPECT_LE(out.volts.cwiseAbs().maxCoeff(), 24.0);
    for (int i = 0; i < 6; ++i)
      if ((out.saturated >> i) & 1u) {
        ++clipped;
        EXPECT_GT(std::abs(out.unsaturated[i]), 24.0);
        EXPECT_EQ(std::abs(out.volts[i]), 24.0);
      }
  }
  EXPECT_GT(clipped, 0);   // the inputs were large enough to exercise the clip
}

TEST(Safety, NonFiniteInputNeverReachesTheOutput) {
  const FlexibleJointModel& fm = model(Phase::DS);
  GravityCompensationController c(fm, ControllerType::A, gains().get(Phase::DS, ControllerType::A),
                                  true, Saturation{});
  ControlOutput out;
  const double bad[] = {std::nan(""), INFINITY, -INFINITY};
  for (double b : bad) {
    for (int field = 0; field < 5; ++field) {
      SensorFrame s;
      JointReference r;
      Vec6* f[] = {&s.q, &s.qdot, &s.theta, &s.theta_dot, &r.qdd};
      (*f[field])[2] = b;
      c.compute(s, r, out);
      EXPECT_TRUE(out.volts.allFinite());
      EXPECT_EQ(out.volts.norm(), 0.0);
      EXPECT_NE(out.fault, kFaultNone);
    }
  }
  // A clean frame after a bad one is controlled normally.
  c.compute(SensorFrame{}, JointReference::setpoint(Vec6::Constant(0.1)), out);
  EXPECT_EQ(out.fault, kFaultNone);
  EXPECT_GT(out.volts.norm(), 1.0);   // position error and gravity compensation
}

TEST(NoAllocation, ControllerCompute) {
  for (Phase phase : {Phase::DS, Phase::LSS, Phase::RSS}) {
    const FlexibleJointModel& fm = model(phase);
    GravityCompensationController c(fm, ControllerType::B, gains().get(phase, ControllerType::B),
                                    true, Saturation{});
    SensorFrame s;
    JointReference r;
    r.q.setConstant(0.1);
    r.qd.setConstant(0.2);
    ControlOutput out;
    long n = 0;
    {
      coman::test::AllocCounter counter;
      for (int i = 0; i < 100; ++i) c.compute(s, r, out);
      n = counter.count();
    }
    EXPECT_EQ(n, 0) << phase_name(phase);
  }
}

}  // namespace
