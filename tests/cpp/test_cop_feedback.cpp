// The CoP / ZMP feedback layer's math (coman/core/cop_feedback.hpp) and the per-leg double
// support law (coman/core/ds_legs.hpp): nothing changes without an error, the CoP command
// stays inside the polygon by the eq. (27) margin, the posture offsets do what they are
// named after on the model, and with the feet apart each leg follows its own reference.
#include <gtest/gtest.h>

#include <random>

#include "coman/core/controller.hpp"
#include "coman/core/cop_feedback.hpp"
#include "coman/core/ds_legs.hpp"
#include "coman/core/load_split.hpp"
#include "coman/core/gains.hpp"
#include "coman/core/planar_dynamics.hpp"
#include "test_support.hpp"

using namespace coman;

namespace {

CopFeedbackInput standing_input() {
  CopFeedbackInput in;
  in.cop = 0.02;
  in.cop_valid = true;
  in.zmp_ref = 0.02;
  in.dcm = in.dcm_ref = 0.02;
  in.omega = std::sqrt(9.81 / 0.34);
  in.v_cop = 0.1;
  return in;
}

JointReference some_reference() {
  JointReference r;
  r.q << -0.39, 0.75, -0.36, -0.30, 0.70, -0.40;
  r.qd << 0.1, -0.2, 0.3, -0.1, 0.2, 0.05;
  r.qdd << 1.0, -2.0, 0.5, 0.3, -0.4, 0.2;
  return r;
}

// Part 4 (standing) as config/daemon.yaml sets it.
CopFeedbackGains hip_momentum_gains() {
  CopFeedbackGains g;
  g.hip_accel_gain = 1000.0;
  g.hip_return_time = 0.3;
  g.max_trunk_accel = 60.0;
  g.hip_edge_excess = 0.02;
  return g;
}

}  // namespace

TEST(CopFeedback, NoErrorLeavesTheReferenceUnchanged) {
  // CoP on its command, DCM on its reference: over 10 s the offsets stay exactly zero and
  // the reference comes back bit for bit, walking (leak) or balancing.
  const PostureOffsets o = posture_offsets(test::stock_models()->lss.rigid);
  for (bool leak : {true, false}) {
    CopFeedbackGains g;
    if (!leak) g = hip_momentum_gains();   // standing: part 4 as the daemon sets it
    CopFeedbackInput in = standing_input();
    in.leak = leak;
    CopFeedbackState s;
    CopFeedbackOutput out;
    for (int k = 0; k < 10000; ++k) cop_feedback_step(g, in, 1e-3, s, out);
    EXPECT_EQ(out.cop_command, in.cop);
    EXPECT_EQ(s.lean, 0.0);
    EXPECT_EQ(s.trunk, 0.0);
    PostureOffsetValues v;
    v.lean_left = v.lean_right = s.lean;
    v.trunk = s.trunk;
    v.trunk_accel = s.trunk_accel;
    EXPECT_EQ(s.trunk_accel, 0.0);
    const JointReference r0 = some_reference();
    JointReference r = r0;
    apply_posture_offsets(o, v, r);
    EXPECT_EQ(r.q, r0.q);
    EXPECT_EQ(r.qd, r0.qd);
    EXPECT_EQ(r.qdd, r0.qdd);
  }
}

TEST(CopFeedback, CommandStaysInsideThePolygonByTheEq27Margin) {
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> p(-1.0, 1.0), v(0.0, 3.0);
  const CopFeedbackGains g;
  for (int k = 0; k < 20000; ++k) {
    CopFeedbackInput in = standing_input();
    in.heel = -0.05 + 0.1 * p(rng);
    in.toe = in.heel + 0.14 + 0.1 * std::abs(p(rng));
    in.dcm = 0.5 * p(rng);          // anywhere, far outside too
    in.v_cop = v(rng);
    CopFeedbackState s;
    CopFeedbackOutput out;
    cop_feedback_step(g, in, 1e-3, s, out);
    const double need = std::max(g.min_margin, in.t_s * in.v_cop / in.alpha_cop);
    const double half = 0.5 * (in.toe - in.heel);
    EXPECT_DOUBLE_EQ(out.margin, std::min(need, half));
    EXPECT_GE(out.cop_command, in.heel + out.margin - 1e-12);
    EXPECT_LE(out.cop_command, in.toe - out.margin + 1e-12);
    // Where the margin fits, the command satisfies eq. (27) for any switch within t_s.
    const double eps = std::min(out.cop_command - in.heel, in.toe - out.cop_command);
    if (need < half) {
      EXPECT_GE(in.alpha_cop * eps - in.t_s * in.v_cop, -1e-12);
    }
    // Inside the allowed band the command is the DCM law itself.
    if (out.cop_desired > in.heel + out.margin && out.cop_desired < in.toe - out.margin) {
      EXPECT_EQ(out.cop_command, out.cop_desired);
    }
  }
}

TEST(CopFeedback, DirectionsOfTheCorrections) {
  const CopFeedbackGains g;
  CopFeedbackOutput out;
  // The CoM ahead of its reference asks for a CoP ahead (Englsberger's law: 1 + k/omega).
  CopFeedbackInput in = standing_input();
  in.dcm = in.dcm_ref + 0.01;
  CopFeedbackState s;
  cop_feedback_step(g, in, 1e-3, s, out);
  EXPECT_NEAR(out.cop_desired - in.zmp_ref, 0.01 * (1.0 + g.k_dcm / in.omega), 1e-15);
  // ... and, the CoP still behind it, the legs lean back (which first moves the CoP forward).
  EXPECT_LT(s.lean, 0.0);
  // A CoP beyond the toe's command: no excess while the polygon takes it; a demand beyond
  // the polygon pitches the trunk forward (hip strategy).
  in = standing_input();
  in.dcm = 0.3;
  s.reset();
  cop_feedback_step(g, in, 1e-3, s, out);
  EXPECT_GT(out.cop_desired, in.toe);
  EXPECT_GT(s.trunk, 0.0);
  // No measurement: nothing is integrated from it.
  in = standing_input();
  in.cop = 0.08;
  in.cop_valid = false;
  s.reset();
  cop_feedback_step(g, in, 1e-3, s, out);
  EXPECT_EQ(s.lean, 0.0);
  // Walking, an offset leaks back to the plan; balancing, it holds.
  for (bool leak : {true, false}) {
    in = standing_input();
    in.leak = leak;
    s.reset();
    s.lean = 0.05;
    for (int k = 0; k < 3000; ++k) cop_feedback_step(g, in, 1e-3, s, out);
    if (leak) {
      EXPECT_LT(std::abs(s.lean), 0.05 * 0.06);
    } else {
      EXPECT_EQ(s.lean, 0.05);
    }
  }
}

TEST(CopFeedback, HipMomentumAcceleratesTheTrunkTowardsTheExcessWithinItsBounds) {
  // Part 4: a demand beyond the toe accelerates the trunk forward at most max_trunk_accel,
  // brakes it to stop at max_trunk (never past it), holds it there while the demand lasts
  // and, the demand gone, returns it upright; the acceleration is the rate's derivative.
  const CopFeedbackGains g = hip_momentum_gains();
  CopFeedbackInput in = standing_input();
  in.leak = false;
  in.dcm = 0.2;   // p_d far beyond the toe
  CopFeedbackState s;
  CopFeedbackOutput out;
  const double dt = 1e-3;
  cop_feedback_step(g, in, dt, s, out);
  EXPECT_GT(out.cop_desired, in.toe);
  EXPECT_NEAR(s.trunk_accel, g.max_trunk_accel, 1e-9);
  double peak = 0.0, prev_rate = s.trunk_rate;
  int arrivals = 0;
  for (int k = 0; k < 1000; ++k) {
    const bool was_at_bound = s.trunk == g.max_trunk;
    cop_feedback_step(g, in, dt, s, out);
    peak = std::max(peak, s.trunk);
    // The tick it arrives at the bound stops what rate is left (at most one tick's worth
    // beyond full braking); every other tick within max_trunk_accel.
    const bool arrival = !was_at_bound && s.trunk == g.max_trunk;
    arrivals += arrival;
    EXPECT_LE(std::abs(s.trunk_accel), (arrival ? 2.0 : 1.0) * g.max_trunk_accel + 1e-9) << k;
    EXPECT_NEAR(s.trunk_accel, (s.trunk_rate - prev_rate) / dt, 1e-9);
    prev_rate = s.trunk_rate;
  }
  EXPECT_LE(peak, g.max_trunk);
  EXPECT_EQ(arrivals, 1);
  EXPECT_EQ(s.trunk, g.max_trunk);   // held at the bound
  in.dcm = in.dcm_ref;                          // the demand gone
  for (int k = 0; k < 3000; ++k) cop_feedback_step(g, in, dt, s, out);
  EXPECT_LT(std::abs(s.trunk), 0.01 * g.max_trunk);
  // A demand behind the heel: backwards.
  s.reset();
  in.dcm = -0.2;
  cop_feedback_step(g, in, dt, s, out);
  EXPECT_NEAR(s.trunk_accel, -g.max_trunk_accel, 1e-9);
}

TEST(CopFeedback, HipMomentumActsWhileTheCopSitsOnAnEdge) {
  // A rolled foot: the flat-foot DCM asks for a CoP inside the polygon while the measured
  // CoP sits on the toe (or heel) edge.  The ankle is saturated, so the hip takes at least
  // hip_edge_excess towards that edge; with hip_edge_excess 0 nothing happens.
  for (double edge_excess : {0.02, 0.0}) {
    CopFeedbackGains g = hip_momentum_gains();
    g.hip_edge_excess = edge_excess;
    for (double sign : {1.0, -1.0}) {
      CopFeedbackInput in = standing_input();
      in.leak = false;
      in.cop = sign > 0 ? in.toe - 0.001 : in.heel + 0.001;
      CopFeedbackState s;
      CopFeedbackOutput out;
      cop_feedback_step(g, in, 1e-3, s, out);
      EXPECT_EQ(out.cop_desired, out.cop_command);   // no excess from the DCM
      if (edge_excess > 0) {
        EXPECT_NEAR(s.trunk_accel, sign * std::min(g.max_trunk_accel, g.hip_accel_gain * edge_excess), 1e-9);
      } else {
        EXPECT_EQ(s.trunk_accel, 0.0);
        EXPECT_EQ(s.trunk, 0.0);
      }
    }
  }
}

TEST(CopFeedback, TheTrunkAccelerationGoesIntoTheReferencesAcceleration) {
  const PostureOffsets o = posture_offsets(test::stock_models()->lss.rigid);
  PostureOffsetValues v;
  v.trunk_accel = 3.0;
  const JointReference r0 = some_reference();
  JointReference r = r0;
  apply_posture_offsets(o, v, r);
  EXPECT_EQ(r.q, r0.q);
  EXPECT_EQ(r.qd, r0.qd);
  EXPECT_TRUE(r.qdd.isApprox(r0.qdd + 3.0 * o.trunk));
}

TEST(CopFeedback, PostureOffsetsLeanTheLegsAndPitchTheTrunkOnTheModel) {
  // On the single-support model (left foot on the ground), from a walking posture: a lean of
  // the left leg turns its shank and thigh by the lean and leaves the trunk, a lean of the
  // right leg leaves its foot flat and the trunk, a trunk pitch leaves both thighs.
  const auto models = test::stock_models();
  const PlanarModel& m = models->lss.rigid;
  PlanarData d(m);
  const PostureOffsets o = posture_offsets(m);
  const Vec6 q0 = some_reference().q;
  auto pitches = [&](const Vec6& q) {
    forward_kinematics(m, d, to_model_coordinates(models->lss, q));
    return std::array<double, 6>{d.phi[0], d.phi[1], d.phi[2], d.phi[3], d.phi[4], d.phi[5]};
  };
  const auto p0 = pitches(q0);
  const double a = 0.05;
  const auto pl = pitches(q0 + a * o.lean_left);
  EXPECT_NEAR(pl[0] - p0[0], a, 1e-12);   // left shank
  EXPECT_NEAR(pl[1] - p0[1], a, 1e-12);   // left thigh
  EXPECT_NEAR(pl[2] - p0[2], 0.0, 1e-12); // trunk
  const auto pr = pitches(q0 + a * o.lean_right);
  EXPECT_NEAR(pr[2] - p0[2], 0.0, 1e-12);   // trunk
  EXPECT_NEAR(pr[3] - p0[3], a, 1e-12);     // right thigh
  EXPECT_NEAR(pr[4] - p0[4], a, 1e-12);     // right shank
  EXPECT_NEAR(pr[5] - p0[5], 0.0, 1e-12);   // right foot stays flat
  const auto pt = pitches(q0 + a * o.trunk);
  EXPECT_NEAR(pt[2] - p0[2], a, 1e-12);
  EXPECT_NEAR(pt[1] - p0[1], 0.0, 1e-12);
  EXPECT_NEAR(pt[3] - p0[3], 0.0, 1e-12);
  // Leaning the support leg forward moves the CoM forward (by about the hip height).
  const double x0 = com_position(m, d, to_model_coordinates(models->lss, q0))[0];
  const double x1 = com_position(m, d, to_model_coordinates(models->lss, Vec6(q0 + a * o.lean_left)))[0];
  EXPECT_GT((x1 - x0) / a, 0.2);
  // The mirror image: the same drive-order offsets for either leg.
  EXPECT_EQ(o.lean_left[kLA], o.lean_right[kRA]);
  EXPECT_EQ(o.lean_left[kLH], o.lean_right[kRH]);
}

TEST(DsLegs, EachLegFollowsItsOwnReference) {
  // With the feet apart the legs' references differ by +-delta.  Legs that are exactly at
  // their own references (link and motor, positions and rates, shifted by the same delta)
  // must see no error: the DS output is then that of equal legs at the mean.  The lumped
  // law alone drives each motor towards the mean instead (-K_m1 delta per drive).
  const auto models = test::stock_models();
  const GainSet gains = load_gains(test::source_path("config/gains.yaml"));
  Vec6 delta;
  delta << 0.08, -0.12, 0.05, -0.05, 0.12, -0.08;   // antisymmetric: left + d, right - d
  for (ControllerType t : {ControllerType::A, ControllerType::B, ControllerType::C}) {
    for (bool tracking : {false, true}) {
      GravityCompensationController c(models->ds, t, gains.get(Phase::DS, t), tracking, Saturation{});
      JointReference mean = some_reference();
      for (int i = 0; i < 3; ++i) {   // equal legs
        mean.q[5 - i] = mean.q[i];
        mean.qd[5 - i] = mean.qd[i];
        mean.qdd[5 - i] = mean.qdd[i];
      }
      ControlOutput o_mean;
      SensorFrame s_mean;
      s_mean.q = mean.q + Vec6::Constant(0.01);
      s_mean.qdot = mean.qd;
      c.compute(s_mean, mean, o_mean);
      s_mean.theta = o_mean.motor.theta + Vec6::Constant(0.002);
      s_mean.theta_dot = o_mean.motor.theta_dot;
      c.compute(s_mean, mean, o_mean);
      EXPECT_EQ(ds_leg_correction(models->ds, c.gains(), tracking, mean, s_mean).norm(), 0.0);

      // The set-point law (tracking off) has no reference rates: legs standing apart.
      const double rate = tracking ? 1.0 : 0.0;
      JointReference apart = mean;
      apart.q += delta;
      apart.qd += 0.5 * rate * delta;
      apart.qdd += 2.0 * rate * delta;
      SensorFrame s = s_mean;
      s.q += delta;
      s.theta += delta;
      s.qdot += 0.5 * rate * delta;
      s.theta_dot += 0.5 * rate * delta;
      ControlOutput o;
      c.compute(s, apart, o);
      const Vec6 dv = ds_leg_correction(models->ds, c.gains(), tracking, apart, s);
      // What each leg's own motion needs from its motor beyond the mean's (feed-forward).
      const Vec6 ff = tracking ? Vec6((models->ds.J.cwiseProduct(2.0 * delta) +
                                       models->ds.D.cwiseProduct(0.5 * delta)).cwiseQuotient(models->ds.KVT))
                               : Vec6::Zero();
      EXPECT_LT((o.unsaturated + dv - o_mean.unsaturated - ff).cwiseAbs().maxCoeff(), 1e-9)
          << controller_name(t) << " tracking " << tracking;
      // Without the correction the legs fight: at least K_m1 |delta| on some drive.
      EXPECT_GT((o.unsaturated - o_mean.unsaturated).cwiseAbs().maxCoeff(),
                0.5 * (c.gains().K_m1.cwiseProduct(delta)).cwiseAbs().maxCoeff());
    }
  }
}

// A shove from behind: the DCM asks for a CoP beyond the toe, the polygon gives its edge, and
// the measured CoP sits ahead of the command on the toe.  The ankle admittance must not
// lean the body forward then (that carried the CoM over the toe: the 0.3 m/s shove tipped
// the robot, docs/experiments.md "Pushes"); the hip strategy takes the excess.  Without
// saturation the admittance still yields to a CoP ahead of its command.
TEST(CopFeedback, NoLeanTowardsAnExcessThePolygonCannotTake) {
  CopFeedbackGains g;
  g.ankle_admittance = 40.0;   // the standing value
  CopFeedbackOutput out;
  CopFeedbackInput in = standing_input();
  in.leak = false;
  in.dcm = 0.12;               // capture point beyond the 0.09 m toe
  in.cop = in.toe;             // the foot on its toe edge, ahead of the command
  CopFeedbackState s;
  for (int k = 0; k < 100; ++k) cop_feedback_step(g, in, 1e-3, s, out);
  ASSERT_GT(out.cop_desired, out.cop_command);
  ASSERT_GT(in.cop, out.cop_command);
  EXPECT_LE(s.lean, 0.0);
  EXPECT_GT(s.trunk, 0.0);
  // The same CoP error with p_d inside the polygon: the ankle yields (leans forward).
  in.dcm = in.dcm_ref;
  s.reset();
  for (int k = 0; k < 100; ++k) cop_feedback_step(g, in, 1e-3, s, out);
  ASSERT_EQ(out.cop_desired, out.cop_command);
  EXPECT_GT(s.lean, 0.0);
}

// The foot-force difference control (load_split.hpp, Kajita et al. 2010): the planned share is
// the lever rule of the planned ZMP between the ankles (clamped; the fallback with the feet
// side by side), and dz moves towards the foot that carries less than its share.
TEST(LoadSplit, ShareIsTheLeverRuleAndDzMovesTheLoadTowardsIt) {
  // Left ankle at 0, right 0.12 ahead: the ZMP 0.03 ahead of the left is a quarter on the right.
  EXPECT_NEAR(planned_right_share(0.03, 0.0, 0.12, 0.5, 0.05), 0.25, 1e-12);
  EXPECT_EQ(planned_right_share(0.14, 0.0, 0.12, 0.5, 0.05), 1.0);    // past the right ankle
  EXPECT_EQ(planned_right_share(0.13, 0.12, 0.0, 0.5, 0.05), 0.0);    // right behind, p past the left ankle
  EXPECT_EQ(planned_right_share(0.02, 0.0, 0.01, 0.3, 0.05), 0.3);    // side by side: the fallback
  LoadSplitGains g;
  g.gain = 1e-3;
  // All the load on the left, the plan wants all on the right: dz grows (right sole down).
  EXPECT_NEAR(load_split_rate(g, 1.0, 170.0, 0.0, 0.0), 1e-3 * 340.0, 1e-12);
  // On its share: no rate; the leak only pulls dz back.
  EXPECT_EQ(load_split_rate(g, 0.25, 75.0, 25.0, 0.0), 0.0);
  g.leak_time = 0.5;
  EXPECT_NEAR(load_split_rate(g, 0.25, 75.0, 25.0, 0.004), -0.008, 1e-12);
  // A right foot over its share: dz shrinks.
  EXPECT_LT(load_split_rate(g, 0.25, 50.0, 50.0, 0.0), 0.0);
}
