// The contact plant (coman_sim): planar floating base, SEA joints, compliant heel/toe
// contacts.  Its rigid-body dynamics are checked against coman_core's LSS model (the
// floating tree with the left foot held fixed must be that model) and for energy
// conservation; its contact forces at rest, its CoP, its step response against the
// reduced DS model, pushes, falls and touchdown.
#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <complex>
#include <cstdio>
#include <vector>

#include "sim_test_support.hpp"

using namespace coman;
using namespace coman::sim;
using coman::test::stock_models;

namespace {

Vec9 random_q9(std::mt19937_64& rng, const PlanarModel& lss) {
  Vec9 q = Vec9::Zero();
  const VecN qj = coman::test::random_q(lss, rng);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  q[0] = u(rng);
  q[1] = u(rng);
  q[2] = u(rng);
  q.segment<6>(3) = qj;   // LSS order is the drive order
  return q;
}

// Generalised velocity map of the floating tree with the left foot fixed: v = G qdot.
Eigen::Matrix<double, 9, 6> left_foot_fixed_G(const FloatingBaseModel& m, const Vec9& q) {
  Eigen::Matrix<double, 9, 6> G;
  FloatingBaseData d;
  const int foot = m.foot[0];
  for (int j = 0; j < 6; ++j) {
    Vec9 v = Vec9::Zero();
    v[3 + j] = 1.0;
    for (int i = 1; i < m.chain_len[foot]; ++i) v[2] -= v[m.bodies[m.chain[foot][i]].coord];
    fb_kinematics(m, d, q, v);
    v[0] = -d.origin_vel[foot][0];
    v[1] = -d.origin_vel[foot][1];
    G.col(j) = v;
  }
  return G;
}

// The floating-base model with the left foot fixed is exactly coman_core's LSS model:
// G^T M G = M_LSS, -G^T (dU/dq) = tau_g,LSS, at random configurations (two independent
// formulations: ours rooted at the upper body, the core's at the support foot).
TEST(FloatingBase, LeftFootFixedIsTheCoreLssModel) {
  auto models = stock_models();
  const FloatingBaseModel m = build_floating_base_model(*models);
  const PlanarModel& lss = models->lss.rigid;
  PlanarData pd(lss);
  FloatingBaseData d;
  std::mt19937_64 rng(17);
  double worst_m = 0.0, worst_g = 0.0;
  for (int k = 0; k < 200; ++k) {
    Vec9 q = random_q9(rng, lss);
    q[2] = -(q[3 + kLA] + q[3 + kLK] + q[3 + kLH]);   // left foot flat, as in the LSS model
    const Eigen::Matrix<double, 9, 6> G = left_foot_fixed_G(m, q);
    fb_kinematics(m, d, q, Vec9::Zero());
    const Mat9 M = fb_mass_matrix(m, d);
    const Vec9 b = fb_bias(m, d);   // v = 0: dU/dq
    const VecN qj = q.segment<6>(3);
    const MatN Ml = mass_matrix(lss, pd, qj);
    const VecN gl = gravity_torque(lss, pd, qj);
    const Eigen::Matrix<double, 6, 6> Mp = G.transpose() * M * G;
    const Vec6 gp = -G.transpose() * b;
    worst_m = std::max(worst_m, (Mp - Ml).cwiseAbs().maxCoeff() / Ml.cwiseAbs().maxCoeff());
    worst_g = std::max(worst_g, (gp - Vec6(gl)).cwiseAbs().maxCoeff() / gl.cwiseAbs().maxCoeff());
  }
  std::printf("floating base with the left foot fixed vs core LSS: max rel |dM| = %.2e, |dtau_g| = %.2e\n",
              worst_m, worst_g);
  EXPECT_LT(worst_m, 1e-12);
  EXPECT_LT(worst_g, 1e-12);
}

// The tree-sparse L^T D L solve equals a dense Cholesky solve, for M and for M plus the
// implicit contact damping h c J^T J of a sole point (what the contact plant factors); and
// M is zero across the legs, the pattern the factorisation relies on.
TEST(FloatingBase, TreeSparseFactorSolvesLikeDenseCholesky) {
  auto models = stock_models();
  const FloatingBaseModel m = build_floating_base_model(*models);
  FloatingBaseData d;
  std::mt19937_64 rng(23);
  std::uniform_real_distribution<double> u(-2.0, 2.0);
  double worst = 0.0;
  for (int k = 0; k < 200; ++k) {
    const Vec9 q = random_q9(rng, models->lss.rigid);
    fb_kinematics(m, d, q, Vec9::Zero());
    Mat9 A = fb_mass_matrix(m, d);
    for (int i = 0; i < 3; ++i)
      for (int j = 0; j < 3; ++j) {
        EXPECT_EQ(A(3 + kLA + i, 3 + kRH + j), 0.0);   // left joints x right joints
        EXPECT_EQ(A(3 + kRH + j, 3 + kLA + i), 0.0);
      }
    if (k % 2) {   // a loaded heel or toe of one foot, damped implicitly
      const int foot = m.foot[k % 4 == 1 ? 0 : 1];
      const Vec2 r = fb_point(d, foot, m.sole[k % 4 == 1 ? 0 : 1] + Vec2(u(rng) * 0.05, 0.0));
      Vec9 jx = Vec9::Zero(), jz = Vec9::Zero();
      fb_add_point_force(m, d, foot, r, Vec2(1.0, 0.0), jx);
      fb_add_point_force(m, d, foot, r, Vec2(0.0, 1.0), jz);
      A += 1e-4 * (4e3 * jz * jz.transpose() + 1.9e3 * jx * jx.transpose());
    }
    Vec9 b;
    for (int i = 0; i < 9; ++i) b[i] = u(rng);
    ASSERT_TRUE(fb_factor(m, A, d));
    const Vec9 x = fb_solve(m, d, b);
    const Vec9 ref = A.llt().solve(b);
    worst = std::max(worst, (x - ref).norm() / ref.norm());
  }
  std::printf("tree-sparse L^T D L vs dense LLT: max relative difference %.2e\n", worst);
  EXPECT_LT(worst, 1e-12);
  Mat9 bad = Mat9::Identity();
  bad(4, 4) = -1.0;
  EXPECT_FALSE(fb_factor(m, bad, d));
}

// M symmetric positive definite and 1/2 v^T M v equal to the body-wise kinetic energy;
// the bias is C v + dU/dq: Mdot - 2C skew in the form v^T (Mdot v - 2 C v) = 0, with
// C v = b(q, v) - b(q, 0) and Mdot by central differences along v.
TEST(FloatingBase, MassMatrixEnergyAndSkewSymmetry) {
  auto models = stock_models();
  const FloatingBaseModel m = build_floating_base_model(*models);
  FloatingBaseData d;
  std::mt19937_64 rng(19);
  std::uniform_real_distribution<double> u(-2.0, 2.0);
  for (int k = 0; k < 100; ++k) {
    const Vec9 q = random_q9(rng, models->lss.rigid);
    Vec9 v;
    for (int i = 0; i < 9; ++i) v[i] = u(rng);
    fb_kinematics(m, d, q, v);
    const Mat9 M = fb_mass_matrix(m, d);
    const Vec9 b = fb_bias(m, d);
    EXPECT_LT((M - M.transpose()).norm(), 1e-14);
    EXPECT_GT(Eigen::SelfAdjointEigenSolver<Mat9>(M).eigenvalues().minCoeff(), 0.0);
    EXPECT_NEAR(0.5 * v.dot(M * v), fb_kinetic_energy(m, d), 1e-12 * (1.0 + fb_kinetic_energy(m, d)));
    fb_kinematics(m, d, q, Vec9::Zero());
    const Vec9 g = fb_bias(m, d);
    const Vec9 cv = b - g;
    const double e = 1e-6;
    fb_kinematics(m, d, q + e * v, Vec9::Zero());
    const Mat9 Mp = fb_mass_matrix(m, d);
    fb_kinematics(m, d, q - e * v, Vec9::Zero());
    const Mat9 Mm = fb_mass_matrix(m, d);
    const Mat9 Mdot = (Mp - Mm) / (2 * e);
    EXPECT_NEAR(v.dot(Mdot * v - 2.0 * cv), 0.0, 1e-6 * (1.0 + std::abs(v.dot(cv))));
    // and C v is quadratic in v
    fb_kinematics(m, d, q, 2.0 * v);
    EXPECT_LT((fb_bias(m, d) - g - 4.0 * cv).norm(), 1e-10 * (1.0 + cv.norm()));
  }
}

// With the ground, motor damping, link friction and input removed the plant conserves its
// energy (rigid-body + gravity + SEA springs + motors): 1e-6 relative over 2 s of RK4 at
// 50 us, in free flight with everything moving.
TEST(ContactPlant, EnergyConservedWithoutContactsOrDamping) {
  auto models = coman::test::undamped_models();
  PlantOptions o;
  o.integrator = Integrator::RK4;
  o.internal_step = 5e-5;
  o.contact.ground = false;
  o.fall = coman::test::no_fall();
  o.saturate_voltage = false;
  std::mt19937_64 rng(23);
  const Vec9 q = random_q9(rng, models->lss.rigid) * 0.5;
  Vec9 v;
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  for (int i = 0; i < 9; ++i) v[i] = u(rng);
  const Vec6 th = q.segment<6>(3) + 0.05 * Vec6::Random(), thd = 0.5 * Vec6::Random();
  for (Integrator integ : {Integrator::RK4, Integrator::SemiImplicitEuler}) {
    o.integrator = integ;
    ContactPlant p(models, o);
    p.set_state(q, v, th, thd);
    const double e0 = p.energy();
    const double z0 = p.truth().com[1];
    double max_rel = 0.0;
    for (int k = 0; k < 2000; ++k) {
      p.step(Vec6::Zero());
      if (k % 10 == 0 || k == 1999) max_rel = std::max(max_rel, std::abs(p.energy() - e0) / std::abs(e0));
    }
    std::printf("[free flight, %s, h = %.0e s] E0 = %.4f J, max |E - E0| / |E0| over 2 s = %.3e "
                "(CoM fell %.2f m)\n", integrator_name(integ), p.internal_step(), e0, max_rel,
                z0 - p.truth().com[1]);
    EXPECT_LT(max_rel, integ == Integrator::RK4 ? 1e-6 : 5e-3);
    EXPECT_FALSE(p.fallen());
  }
}

struct Standing {
  std::unique_ptr<ContactPlant> plant;
  SimulationLog log;
};

Standing stand_with_pd(const Vec6& setpoint, double t_step, double duration,
                       const PlantOptions& o = {}) {
  auto models = stock_models();
  Standing s;
  s.plant = std::make_unique<ContactPlant>(models, o);
  BaselineMotorPd pd(models);
  pd.add_setpoint(t_step, setpoint);
  s.log = simulate(*s.plant, pd, duration);
  return s;
}

Vec2 sensor_world(const ContactPlant& p, int side) {
  const FloatingBaseModel& m = p.floating_model();
  const FootTruth& f = side == 0 ? p.truth().left : p.truth().right;
  return f.sole + rotate(f.pitch, m.ft_sensor[side] - m.sole[side]);
}

// Standing flat with feet together under the baseline PD: at rest the ground carries the
// weight, the FT readings carry it, and the CoP from the FT readings is the true CoP
// (which sits under the CoM).
TEST(ContactPlant, StandingAtRestCarriesTheWeight) {
  Standing s = stand_with_pd(Vec6::Zero(), 0.0, 2.0);
  ContactPlant& p = *s.plant;
  ASSERT_FALSE(p.fallen());
  const PlantTruth& t = p.truth();
  const double w = p.floating_model().total_mass * p.floating_model().gravity;
  const double fz = t.left.force[1] + t.right.force[1];
  const SensorFrame& f = p.sensors();
  const double fz_ft = rotate(t.left.pitch, Vec2(f.ft_left[0], f.ft_left[2]))[1] +
                       rotate(t.right.pitch, Vec2(f.ft_right[0], f.ft_right[2]))[1];
  const double cop_ft = coman::test::cop_from_frames(p, sensor_world(p, 0), t.left.pitch,
                                                     sensor_world(p, 1), t.right.pitch);
  std::printf("standing at rest: sum F_z = %.9f N (weight %.9f N), FT %.9f N; CoP true %.6f m, "
              "from FT %.6f m, CoM x %.6f m; penetration heel %.3f mm toe %.3f mm\n",
              fz, w, fz_ft, t.cop_x, cop_ft, t.com[0], 1e3 * p.contact_points()[0].depth,
              1e3 * p.contact_points()[1].depth);
  // The contact parameters at this rest state (docs/sim.md, contact model table): the heel's
  // share of a foot's load, the vertical bounce mode sqrt(4k/m) of the robot on its four
  // springs, the effective Hunt-Crossley damping sum k c_hc d against the critical 2 sqrt(4 k m),
  // and the horizontal mode's damping ratio 4 c_t / (2 sqrt(4 k_t m)).
  {
    const ContactOptions& c = p.options().contact;
    const double m = p.floating_model().total_mass;
    const auto& cps = p.contact_points();
    double c_eff = 0.0;
    for (const ContactPoint& cp : cps) c_eff += c.stiffness * c.damping * cp.depth;
    const double omega = std::sqrt(4.0 * c.stiffness / m);
    const double c_crit = 2.0 * std::sqrt(4.0 * c.stiffness * m);
    std::printf("standing at rest: heel share of the left foot's load %.1f %%; vertical bounce "
                "sqrt(4k/m) = %.1f rad/s (%.1f Hz); sum k c_hc d = %.0f N s/m vs 2 sqrt(4 k m) = %.0f "
                "(zeta %.3f); horizontal 4 c_t / 2 sqrt(4 k_t m) = %.3f\n",
                100.0 * cps[0].force[1] / (cps[0].force[1] + cps[1].force[1]), omega,
                omega / (2.0 * std::acos(-1.0)), c_eff, c_crit, c_eff / c_crit,
                4.0 * c.tangential_damping / (2.0 * std::sqrt(4.0 * c.tangential_stiffness * m)));
  }
  EXPECT_NEAR(fz, w, 1e-6 * w);
  EXPECT_NEAR(fz_ft, w, 1e-6 * w);
  EXPECT_NEAR(cop_ft, t.cop_x, 1e-9);
  EXPECT_NEAR(t.cop_x, t.com[0], 1e-5);
  EXPECT_TRUE(t.cop_in_support);
  EXPECT_EQ(t.phase, Phase::DS);
  EXPECT_LT(t.com_vel.norm(), 1e-5);
  for (const ContactPoint& c : p.contact_points()) {
    EXPECT_TRUE(c.loaded);
    EXPECT_GT(c.depth, 0.0);
    EXPECT_LT(c.depth, 1e-3);   // a fraction of a millimetre
  }
}

// While it moves (the Fig. 2 step, a push), the CoP from the FT readings equals the true
// CoP every tick.
TEST(ContactPlant, CopFromFtEqualsTrueCopWhileMoving) {
  auto models = stock_models();
  ContactPlant p(models);
  BaselineMotorPd pd(models);
  pd.add_setpoint(0.1, coman::test::fig2_setpoint());
  Push push;
  push.magnitude = 25.0;
  push.start = 1.2;
  push.duration = 0.1;
  p.add_push(push);
  Vec6 V;
  double worst = 0.0, span_lo = 1.0, span_hi = -1.0;
  for (int k = 0; k < 2000; ++k) {
    pd.compute(p.sensors(), p.time(), V);
    p.step(V);
    const PlantTruth& t = p.truth();
    const double cop = coman::test::cop_from_frames(p, sensor_world(p, 0), t.left.pitch,
                                                    sensor_world(p, 1), t.right.pitch);
    ASSERT_TRUE(std::isfinite(t.cop_x));
    worst = std::max(worst, std::abs(cop - t.cop_x));
    span_lo = std::min(span_lo, t.cop_x);
    span_hi = std::max(span_hi, t.cop_x);
  }
  ASSERT_FALSE(p.fallen());
  std::printf("CoP moved over [%.4f, %.4f] m; max |CoP(FT) - CoP(true)| = %.2e m\n", span_lo,
              span_hi, worst);
  EXPECT_LT(worst, 1e-9);
  EXPECT_GT(span_hi - span_lo, 0.02);   // the CoP really moved
}

// Sec. 5.1 / Fig. 2: 0.3 rad set-point steps on all sagittal joints, baseline PD, standing
// in DS.  The contact plant (default integrator) agrees with the reduced DS model (RK4, so
// that its integration error does not add) to 12 mrad at every instant (observed 8.7) and
// 1 mrad at rest (observed 0.12).
// They differ because the contact robot stands on compliant feet (sub-millimetre sinking,
// a foot pitch of a few mrad that follows the CoP), its feet are free bodies that roll when the CoP
// reaches the heel or toe during the transient (the bolted DS base cannot), and its two legs
// are separate chains coupled through the ground instead of one lumped chain.
TEST(ContactPlant, StepResponseAgreesWithReducedDs) {
  auto models = stock_models();
  const Vec6 sp = coman::test::fig2_setpoint();
  Standing c = stand_with_pd(sp, 0.2, 3.0);
  ASSERT_FALSE(c.plant->fallen());
  PlantOptions ro;
  ro.integrator = Integrator::RK4;
  ReducedPlant r(models, ro);
  BaselineMotorPd pd(models);
  pd.add_setpoint(0.2, sp);
  const SimulationLog rl = simulate(r, pd, 3.0);
  ASSERT_EQ(rl.rows, c.log.rows);
  const Eigen::MatrixXd dq = c.log.q - rl.q;
  const double max_err = dq.cwiseAbs().maxCoeff();
  const double end_err = dq.bottomRows(1).cwiseAbs().maxCoeff();
  double peak_c = 0.0, peak_r = 0.0;   // overshoot of the ankle
  for (Eigen::Index k = 0; k < rl.rows; ++k) {
    peak_c = std::min(peak_c, c.log.q(k, kLA));
    peak_r = std::min(peak_r, rl.q(k, kLA));
  }
  const double ub_err = (c.log.upper_body.col(2) - rl.upper_body.col(2)).cwiseAbs().maxCoeff();
  std::printf("Fig. 2 step (ankle -0.3, knee +0.3, hip +0.3 rad): contact vs reduced DS: max |dq| = "
              "%.2e rad, at 3 s %.2e rad; upper-body pitch max diff %.2e rad; ankle peak %.4f vs "
              "%.4f rad; CoP at rest %.4f vs %.4f m\n",
              max_err, end_err, ub_err, peak_c, peak_r, c.log.cop_x[c.log.rows - 1],
              rl.cop_x[rl.rows - 1]);
  EXPECT_LT(max_err, 1.2e-2);
  EXPECT_LT(end_err, 1e-3);
  for (int i = 0; i < 6; ++i) EXPECT_NEAR(c.log.q(c.log.rows - 1, i), sp[i], 2e-3);

  // The same run tick by tick: how long the feet stand on their heels only (toes unloaded:
  // the CoP at the heel edge), the largest foot pitch and sole penetration.
  {
    ContactPlant p(models);
    BaselineMotorPd pd2(models);
    pd2.add_setpoint(0.2, sp);
    Vec6 V;
    int heels_only = 0;
    double max_pitch = 0.0, max_flat_pitch = 0.0, max_depth = 0.0;
    for (int k = 0; k < 3000; ++k) {
      pd2.compute(p.sensors(), p.time(), V);
      p.step(V);
      const PlantTruth& t = p.truth();
      if (t.left.heel && !t.left.toe && t.right.heel && !t.right.toe) ++heels_only;
      max_pitch = std::max({max_pitch, std::abs(t.left.pitch), std::abs(t.right.pitch)});
      if (t.left.heel && t.left.toe && t.right.heel && t.right.toe)   // flat on the soles
        max_flat_pitch = std::max({max_flat_pitch, std::abs(t.left.pitch), std::abs(t.right.pitch)});
      for (const ContactPoint& cp : p.contact_points()) max_depth = std::max(max_depth, cp.depth);
    }
    std::printf("Fig. 2 step, contact plant: on the heels only (CoP at the heel edge) for %.0f ms; "
                "max |foot pitch| %.2f mrad, %.2f with heels and toes loaded (at rest %.2f); max "
                "penetration %.3f mm\n",
                1e3 * heels_only * p.io_period(), 1e3 * max_pitch, 1e3 * max_flat_pitch,
                1e3 * std::abs(p.truth().left.pitch), 1e3 * max_depth);
    EXPECT_FALSE(p.fallen());
  }

  // The literal +0.3 rad on every joint leans the upper body back 0.9 rad with the CoM behind
  // the heel: both plants fall (upper-body pitch past the 0.8 rad bound).
  {
    const Vec6 back = Vec6::Constant(0.3);
    auto com_ahead_of_ankle = [&](const Vec6& q) {   // static posture, bolted feet
      ReducedPlant rp(models);
      InitialState is;
      is.q = q;
      rp.reset(is);
      return rp.truth().com[0] - rp.truth().left.sole[0];
    };
    Standing cb = stand_with_pd(back, 0.2, 3.0);
    ReducedPlant rb(models, ro);
    BaselineMotorPd pdb(models);
    pdb.add_setpoint(0.2, back);
    simulate(rb, pdb, 3.0);
    std::printf("literal +0.3 rad step at 0.2 s: CoM x - ankle x = %.1f mm at that posture "
                "(Fig. 2 set-point: %+.1f mm); contact plant falls at t = %.3f s (%s), reduced DS "
                "(RK4) at t = %.3f s (%s)\n",
                1e3 * com_ahead_of_ankle(back), 1e3 * com_ahead_of_ankle(sp),
                cb.plant->truth().fall_time, fall_reason_name(cb.plant->truth().fall_reason),
                rb.truth().fall_time, fall_reason_name(rb.truth().fall_reason));
    EXPECT_TRUE(cb.plant->fallen());
    EXPECT_TRUE(rb.fallen());
  }
}

// The default integrator (semi-implicit Euler, 0.2 ms, contact damping implicit) against
// RK4 at 25 us on the Fig. 2 step: link positions within 1 mrad (observed 0.46 mrad; the
// scheme is first order, so 0.1 ms halves it); a coarser 0.5 ms step is still stable (the
// implicit damping) but less accurate.
TEST(ContactPlant, DefaultIntegratorAccuracy) {
  const Vec6 sp = coman::test::fig2_setpoint();
  PlantOptions ref_o;
  ref_o.integrator = Integrator::RK4;
  ref_o.internal_step = 2.5e-5;
  const Standing ref = stand_with_pd(sp, 0.2, 1.5, ref_o);
  double dq_default = 0.0, dq_fine = 0.0;
  for (double h : {0.0, 1e-4, 5e-4}) {
    PlantOptions o;
    o.internal_step = h;   // 0: the default
    const Standing s = stand_with_pd(sp, 0.2, 1.5, o);
    ASSERT_FALSE(s.plant->fallen());
    const double dq = (s.log.q - ref.log.q).cwiseAbs().maxCoeff();
    const double dfz = (s.log.ft_left.col(2) - ref.log.ft_left.col(2)).cwiseAbs().maxCoeff();
    std::printf("[semi-implicit Euler, h = %.1f ms] vs RK4 at 25 us: max |dq| = %.2e rad, max |dF_z| "
                "= %.2f N (left foot)\n", 1e3 * s.plant->internal_step(), dq, dfz);
    if (h == 0.0) {
      EXPECT_EQ(s.plant->internal_step(), 2e-4);
      dq_default = dq;
    }
    if (h == 1e-4) dq_fine = dq;
  }
  EXPECT_LT(dq_default, 1e-3);
  EXPECT_LT(dq_fine, 0.7 * dq_default);   // first order: the error shrinks with the step

  // Why an implicit step: the plant's own dynamics linearised at stance (the reset state,
  // friction anchors at the contact points) by central differences of accelerations() over
  // the 30 states (q, v, theta, theta_dot); the constant voltages drop out of the Jacobian.
  auto models = stock_models();
  ContactPlant p(models);
  for (int i = 0; i < ContactPlant::kPoints; ++i) p.set_anchor(i, p.contact_points()[i].pos[0]);
  PlantState s0 = p.save();
  using Vec30 = Eigen::Matrix<double, 30, 1>;
  Vec30 x0;
  x0 << s0.q.head<9>(), s0.v.head<9>(), s0.theta, s0.theta_dot;
  auto f = [&](const Vec30& x) {
    PlantState s = s0;
    s.q.head<9>() = x.segment<9>(0);
    s.v.head<9>() = x.segment<9>(9);
    s.theta = x.segment<6>(18);
    s.theta_dot = x.segment<6>(24);
    p.restore(s);
    Vec9 a;
    Vec6 b;
    p.accelerations(Vec6::Zero(), a, b);
    Vec30 dx;
    dx << x.segment<9>(9), a, x.segment<6>(24), b;
    return dx;
  };
  Eigen::Matrix<double, 30, 30> A;
  for (int j = 0; j < 30; ++j) {
    const double e = 1e-7 * std::max(1.0, std::abs(x0[j]));
    Vec30 xp = x0, xm = x0;
    xp[j] += e;
    xm[j] -= e;
    A.col(j) = (f(xp) - f(xm)) / (2.0 * e);
  }
  const Eigen::EigenSolver<Eigen::Matrix<double, 30, 30>> es(A);
  std::vector<std::complex<double>> ev(es.eigenvalues().data(), es.eigenvalues().data() + 30);
  std::sort(ev.begin(), ev.end(), [](auto a, auto b) { return a.real() < b.real(); });
  double osc_max = 0.0;   // largest |lambda| of an oscillatory (complex) pair
  for (const auto& l : ev)
    if (std::abs(l.imag()) > 1e-6 * std::abs(l)) osc_max = std::max(osc_max, std::abs(l));
  std::printf("linearised at stance: fastest eigenvalues %.3e, %.3e, %.3e, %.3e 1/s; largest "
              "oscillatory |lambda| %.0f rad/s; explicit-step limit 2/|lambda_min| = %.3f ms\n",
              ev[0].real(), ev[1].real(), ev[2].real(), ev[3].real(), osc_max,
              1e3 * 2.0 / std::abs(ev[0]));
  EXPECT_LT(ev[0].real(), -1e3);   // stiff: an explicit 0.2 ms step would not be stable
}

// A foot rolls: pushed forwards the robot rocks onto its toes (heels unloaded) and comes
// back; pushed much harder it falls, the fall is reported and step() stops.
TEST(ContactPlant, PushRollsTheFeetAndALargePushFalls) {
  auto models = stock_models();
  for (double magnitude : {25.0, 150.0}) {
    ContactPlant p(models);
    BaselineMotorPd pd(models);
    Push push;
    push.magnitude = magnitude;
    push.start = 0.2;
    push.duration = 0.15;
    push.point = Vec2(0.0, 0.2);
    p.add_push(push);
    Vec6 V;
    bool heel_lifted = false, toe_kept = true;
    for (int k = 0; k < 3000 && !p.fallen(); ++k) {
      pd.compute(p.sensors(), p.time(), V);
      p.step(V);
      const PlantTruth& t = p.truth();
      if (!t.left.heel && !t.right.heel) {
        heel_lifted = true;
        toe_kept = toe_kept && t.left.toe && t.right.toe;
      }
    }
    if (magnitude < 100.0) {
      std::printf("[push %.0f N, 0.15 s] heels lifted: %s; recovered, CoP %.4f m\n", magnitude,
                  heel_lifted ? "yes" : "no", p.truth().cop_x);
      EXPECT_TRUE(heel_lifted);
      EXPECT_TRUE(toe_kept);
      EXPECT_FALSE(p.fallen());
      EXPECT_TRUE(p.truth().left.heel && p.truth().right.heel);   // back on the whole sole
      continue;
    }
    ASSERT_TRUE(p.fallen());
    const PlantTruth t = p.truth();
    std::printf("[push %.0f N, 0.15 s] fall at t = %.3f s: %s (pitch %.3f rad, height %.3f m)\n",
                magnitude, t.fall_time, fall_reason_name(t.fall_reason), t.upper_body_pitch,
                t.upper_body_pos[1]);
    EXPECT_TRUE(t.fall_reason == FallReason::PitchAbove || t.fall_reason == FallReason::HeightBelow);
    const SensorFrame before = p.sensors();
    const double time = p.time();
    for (int k = 0; k < 10; ++k) p.step(Vec6::Constant(5.0));
    EXPECT_EQ(p.time(), time);
    EXPECT_TRUE(coman::test::bit_equal(before, p.sensors()));
    EXPECT_TRUE(p.truth().fallen);
  }
}

// Touchdown: dropped from 2 cm the robot lands (an impact of a few body weights), settles
// and stands; nothing blows up.
TEST(ContactPlant, TouchdownFromADrop) {
  auto models = stock_models();
  ContactPlant p(models);
  Vec9 q = p.q();
  q[1] += 0.02;
  p.set_state(q, Vec9::Zero(), p.sensors().theta, p.sensors().theta_dot);
  EXPECT_TRUE(p.truth().airborne);
  BaselineMotorPd pd(models);
  Vec6 V;
  double peak = 0.0;
  int first_contact = -1;
  for (int k = 0; k < 2000; ++k) {
    pd.compute(p.sensors(), p.time(), V);
    p.step(V);
    const PlantTruth& t = p.truth();
    peak = std::max(peak, t.left.force[1] + t.right.force[1]);
    if (first_contact < 0 && !t.airborne) first_contact = k;
  }
  const double w = p.floating_model().total_mass * p.floating_model().gravity;
  std::printf("drop from 2 cm: contact after %d ms (free fall: %.1f ms), peak F_z = %.0f N = %.1f "
              "body weights; at rest %.6f N\n", first_contact, 1e3 * std::sqrt(2 * 0.02 / 9.81),
              peak, peak / w, p.truth().left.force[1] + p.truth().right.force[1]);
  ASSERT_FALSE(p.fallen());
  EXPECT_NEAR(first_contact, 1e3 * std::sqrt(2 * 0.02 / 9.81), 2.0);
  EXPECT_GT(peak, 1.5 * w);
  EXPECT_LT(peak, 50.0 * w);
  EXPECT_NEAR(p.truth().left.force[1] + p.truth().right.force[1], w, 1e-3 * w);
}

// Resetting onto one foot: single support on the left foot with the right leg lifted;
// the right foot is in the air, the phase comes out as LSS.
TEST(ContactPlant, SingleSupportFromTheContacts) {
  auto models = stock_models();
  ContactPlant p(models);
  InitialState s;
  s.phase = Phase::LSS;
  s.q << 0.0, 0.0, 0.0, -0.3, 0.6, -0.3;   // right knee bent: foot 2-3 cm up
  p.reset(s);
  EXPECT_EQ(p.truth().phase, Phase::LSS);
  EXPECT_TRUE(p.truth().left.contact);
  EXPECT_FALSE(p.truth().right.contact);
  EXPECT_GT(p.truth().right.sole[1], 0.01);
  EXPECT_EQ(p.sensors().ft_right.norm(), 0.0);
  // Static support foot: at reset the left sole carries the whole weight with no transient.
  const double w = p.floating_model().total_mass * p.floating_model().gravity;
  std::printf("on the left foot (right knee bent 0.6 rad): penetration heel %.3f mm toe %.3f mm\n",
              1e3 * p.contact_points()[0].depth, 1e3 * p.contact_points()[1].depth);
  EXPECT_NEAR(p.truth().left.force[1], w, 1e-6 * w);
}

}  // namespace
