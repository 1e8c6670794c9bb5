// The reduced plant (coman_sim): the paper's switched DS / LSS / RSS models.
#include <gtest/gtest.h>

#include <cstdio>

#include "sim_test_support.hpp"

using namespace coman;
using namespace coman::sim;
using coman::test::stock_models;

namespace {

const Phase kPhases[] = {Phase::DS, Phase::LSS, Phase::RSS};

// A moving state: posture inside the limits, links and motors moving, springs wound up.
InitialState moving_state(const FlexibleJointModel& fm, Phase ph, std::mt19937_64& rng) {
  InitialState s;
  s.phase = ph;
  const VecN qm = 0.3 * coman::test::random_q(fm.rigid, rng);
  s.q = fm.S * qm;
  s.qdot = fm.S * coman::test::random_v(fm.nq(), rng, 0.5);
  s.motors_at_equilibrium = false;
  s.theta = s.q + 0.05 * Vec6::Random();
  s.theta_dot = 0.5 * Vec6::Random();
  return s;
}

// Every phase's equations are coman_core's: the accelerations the integrator uses are
// bit-identical to flexible_forward_dynamics (no push active).
TEST(ReducedPlant, AccelerationsEqualCoreExactly) {
  auto models = stock_models();
  std::mt19937_64 rng(3);
  for (Phase ph : kPhases) {
    ReducedPlant p(models);
    const FlexibleJointModel& fm = models->model(ph);
    for (int trial = 0; trial < 20; ++trial) {
      p.reset(moving_state(fm, ph, rng));
      for (int k = 0; k < trial; ++k) p.step(Vec6::Constant(2.0));   // states the integrator reached
      const Vec6 V = 10.0 * Vec6::Random();
      VecN qdd;
      Vec6 thdd;
      p.accelerations(V, qdd, thdd);
      PlanarData d(fm.rigid);
      VecN qdd_core;
      Vec6 thdd_core;
      flexible_forward_dynamics(fm, d, p.q_model(), p.v_model(), p.sensors().theta,
                                p.sensors().theta_dot, V, qdd_core, thdd_core);
      ASSERT_EQ(qdd.size(), fm.nq());
      for (int i = 0; i < fm.nq(); ++i) EXPECT_EQ(qdd[i], qdd_core[i]) << phase_name(ph) << " link " << i;
      for (int i = 0; i < kNumDrives; ++i) EXPECT_EQ(thdd[i], thdd_core[i]) << phase_name(ph) << " motor " << i;
      EXPECT_EQ(&p.model(), &fm);
    }
  }
}

// A push enters as J^T F on the upper body: equal to the core accelerations plus
// M^-1 J^T F (finite-difference Jacobian of the push point as the check).
TEST(ReducedPlant, PushEntersAsUpperBodyForce) {
  auto models = stock_models();
  ReducedPlant p(models);
  std::mt19937_64 rng(5);
  InitialState s = moving_state(models->lss, Phase::LSS, rng);
  p.reset(s);
  VecN a0;
  Vec6 b0;
  p.accelerations(Vec6::Zero(), a0, b0);
  Push push;
  push.magnitude = 30.0;
  push.direction = Vec2(1.0, 0.5);
  push.start = -1.0;
  push.duration = 10.0;
  push.point = Vec2(0.02, 0.2);
  p.add_push(push);
  VecN a1;
  Vec6 b1;
  p.accelerations(Vec6::Zero(), a1, b1);
  // Expected: M (a1 - a0) = J^T F with J of the point by central differences.
  const FlexibleJointModel& fm = models->lss;
  PlanarData d(fm.rigid);
  const int ub = fm.rigid.frame_index("upper_body");
  const VecN q = p.q_model();
  const Vec2 F = 30.0 * Vec2(1.0, 0.5).normalized();
  auto point = [&](const VecN& x) {
    forward_kinematics(fm.rigid, d, x);
    const PlanarFrame& f = fm.rigid.frames[ub];
    return Vec2(d.origin[f.body] + rotate(d.phi[f.body], f.pos + push.point));
  };
  VecN jtf(fm.nq());
  for (int j = 0; j < fm.nq(); ++j) {
    VecN qp = q, qm = q;
    qp[j] += 1e-6;
    qm[j] -= 1e-6;
    jtf[j] = ((point(qp) - point(qm)) / 2e-6).dot(F);
  }
  const VecN lhs = mass_matrix(fm.rigid, d, q) * (a1 - a0);
  EXPECT_LT((lhs - jtf).norm(), 1e-6 * jtf.norm()) << lhs.transpose() << " vs " << jtf.transpose();
  EXPECT_EQ((b1 - b0).norm(), 0.0);   // the motors do not feel it
}

// Without damping or input the switched model is conservative: stored energy constant to
// 1e-6 relative over 10 s (RK4 at 0.1 ms), for each phase.  For information the symplectic
// integrators at 1 ms (velocity Verlet, the default; semi-implicit Euler) on the same run:
// the unactuated, undamped robot collapses into a fast chaotic swing where 1 ms is coarse;
// their energy error stays bounded (printed; DefaultIntegratorAccuracy is the realistic
// check).
TEST(ReducedPlant, EnergyConservedWithoutDampingOrInput) {
  auto models = coman::test::undamped_models();
  std::mt19937_64 rng(11);
  for (Phase ph : kPhases) {
    const InitialState s = moving_state(models->model(ph), ph, rng);
    for (Integrator integ : {Integrator::RK4, Integrator::Verlet, Integrator::SemiImplicitEuler}) {
      PlantOptions o;
      o.integrator = integ;
      o.internal_step = integ == Integrator::RK4 ? 1e-4 : 0.0;
      o.fall = coman::test::no_fall();
      o.saturate_voltage = false;
      ReducedPlant p(models, o);
      p.reset(s);
      const double e0 = p.energy();
      double max_rel = 0.0;
      for (int k = 0; k < 10000; ++k) {
        p.step(Vec6::Zero());
        if (k % 10 == 0 || k == 9999) max_rel = std::max(max_rel, std::abs(p.energy() - e0) / std::abs(e0));
      }
      std::printf("[%s, %s, h = %.1e s] E0 = %.6f J, max |E - E0| / |E0| over 10 s = %.3e\n",
                  phase_name(ph), integrator_name(integ), p.internal_step(), e0, max_rel);
      EXPECT_FALSE(p.fallen());
      const double bound = integ == Integrator::RK4 ? 1e-6 : 0.5;
      EXPECT_LT(max_rel, bound) << phase_name(ph) << " " << integrator_name(integ);
    }
  }
}

// The default integrator (velocity Verlet, one 1 ms step per tick) against RK4 at 0.1 ms on
// the Fig. 2 set-point step under the baseline PD: link positions within 2e-4 rad.
TEST(ReducedPlant, DefaultIntegratorAccuracy) {
  auto models = stock_models();
  for (Phase ph : {Phase::DS, Phase::LSS}) {
    Vec6 sp = coman::test::fig2_setpoint();
    if (ph != Phase::DS) {
      sp *= 0.5;
      sp[kRK] += 0.2;
    }
    auto run = [&](Integrator integ, double h) {
      PlantOptions o;
      o.integrator = integ;
      o.internal_step = h;
      ReducedPlant p(models, o);
      InitialState s;
      s.phase = ph;
      p.reset(s);
      BaselineMotorPd pd(models, ph);
      pd.add_setpoint(0.2, sp);
      return simulate(p, pd, 2.0);
    };
    const SimulationLog ref = run(Integrator::RK4, 1e-4);
    for (Integrator integ : {Integrator::Default, Integrator::SemiImplicitEuler, Integrator::RK4}) {
      const SimulationLog log = run(integ, 0.0);
      const double dq = (log.q - ref.q).cwiseAbs().maxCoeff();
      const double df = (log.ft_left - ref.ft_left).cwiseAbs().maxCoeff();
      std::printf("[%s, %s at 1 ms] vs RK4 at 0.1 ms: max |dq| = %.2e rad, max |dFT| = %.3f\n",
                  phase_name(ph), integ == Integrator::Default ? "default (velocity-verlet)"
                                                              : integrator_name(integ), dq, df);
      if (integ == Integrator::Default) {
        EXPECT_LT(dq, 2e-4) << phase_name(ph);
      }
    }
  }
}

// The state map at a switch: DS -> SS keeps every drive-order link and motor value, the
// upper body and the CoM; SS -> DS keeps the support leg's links, the motors, the upper
// body; the swing leg keeps its angles as offsets frozen through DS and takes the support
// leg's velocities (touchdown).  LSS <-> RSS directly is rejected.
TEST(ReducedPlant, PhaseSwitchStateMapIsContinuous) {
  auto models = stock_models();
  for (Phase ss : {Phase::LSS, Phase::RSS}) {
    ReducedPlant p(models);
    InitialState s;
    s.q = coman::test::fig2_setpoint() * 0.3;
    s.qdot << 0.1, -0.2, 0.3, 0.3, -0.2, 0.1;
    p.reset(s);
    BaselineMotorPd pd_ds(models, Phase::DS);
    Vec6 V;
    for (int k = 0; k < 50; ++k) {
      pd_ds.compute(p.sensors(), p.time(), V);
      p.step(V);
    }
    const SensorFrame a = p.sensors();
    const PlantTruth ta = p.truth();
    p.set_phase(ss);
    const SensorFrame b = p.sensors();
    const PlantTruth tb = p.truth();
    EXPECT_EQ(p.phase(), ss);
    EXPECT_EQ(b.seq, a.seq);
    for (int i = 0; i < 6; ++i) {
      EXPECT_EQ(b.q[i], a.q[i]) << "DS->" << phase_name(ss) << " q " << i;
      EXPECT_EQ(b.qdot[i], a.qdot[i]);
      EXPECT_EQ(b.theta[i], a.theta[i]);
      EXPECT_EQ(b.theta_dot[i], a.theta_dot[i]);
    }
    EXPECT_NEAR(tb.upper_body_pitch, ta.upper_body_pitch, 1e-12);
    EXPECT_LT((tb.upper_body_pos - ta.upper_body_pos).norm(), 1e-12);
    EXPECT_LT((tb.com - ta.com).norm(), 1e-12);
    EXPECT_LT((tb.com_vel - ta.com_vel).norm(), 1e-12);

    // Single support: swing the free leg away from the support leg.
    BaselineMotorPd pd_ss(models, ss);
    Vec6 sp = coman::test::fig2_setpoint() * 0.3;
    const bool left = ss == Phase::LSS;
    (left ? sp[kRK] : sp[kLK]) += 0.5;
    (left ? sp[kRH] : sp[kLH]) -= 0.3;
    pd_ss.add_setpoint(-std::numeric_limits<double>::infinity(), sp);
    for (int k = 0; k < 300; ++k) {
      pd_ss.compute(p.sensors(), p.time(), V);
      p.step(V);
    }
    ASSERT_FALSE(p.fallen());
    const SensorFrame c = p.sensors();
    const PlantTruth tc = p.truth();
    const int sup[3] = {left ? kLA : kRA, left ? kLK : kRK, left ? kLH : kRH};
    const int sw[3] = {left ? kRA : kLA, left ? kRK : kLK, left ? kRH : kLH};
    EXPECT_GT(std::abs(c.q[sw[1]] - c.q[sup[1]]), 0.1);   // the legs differ before the switch
    EXPECT_THROW(p.set_phase(left ? Phase::RSS : Phase::LSS), OptionsError);
    const double e_before = p.energy();
    p.set_phase(Phase::DS);
    const double e_after = p.energy();
    const SensorFrame d = p.sensors();
    const PlantTruth td = p.truth();
    for (int j = 0; j < 3; ++j) {
      EXPECT_EQ(d.q[sup[j]], c.q[sup[j]]) << phase_name(ss) << "->DS support joint " << j;
      EXPECT_EQ(d.qdot[sup[j]], c.qdot[sup[j]]);
      // The swing leg keeps its angles as offsets from the lumped DS joints: (q - x) + x,
      // exact up to the rounding of that sum (an ulp).
      EXPECT_NEAR(d.q[sw[j]], c.q[sw[j]], 4 * std::numeric_limits<double>::epsilon());
      EXPECT_EQ(d.qdot[sw[j]], c.qdot[sup[j]]);  // and lands: the support leg's velocities
    }
    for (int i = 0; i < 6; ++i) {
      EXPECT_EQ(d.theta[i], c.theta[i]);
      EXPECT_EQ(d.theta_dot[i], c.theta_dot[i]);
    }
    EXPECT_NEAR(td.upper_body_pitch, tc.upper_body_pitch, 1e-12);
    EXPECT_LT((td.upper_body_pos - tc.upper_body_pos).norm(), 1e-12);
    std::printf("[%s -> DS] swing-leg jump %.4f rad (knee), CoM jump %.2f mm, energy %.3f -> %.3f J\n",
                phase_name(ss), c.q[sw[1]] - c.q[sup[1]], 1e3 * (td.com - tc.com).norm(),
                e_before, e_after);
    // The motion continues smoothly from the mapped state.
    for (int k = 0; k < 100; ++k) {
      pd_ds.compute(p.sensors(), p.time(), V);
      p.step(V);
    }
    EXPECT_FALSE(p.fallen());
  }
}

// Sensor frame of a known state: drive-order links, motors, torque P (theta - q).
TEST(ReducedPlant, SensorsAreTheStateInDriveOrder) {
  auto models = stock_models();
  std::mt19937_64 rng(21);
  for (Phase ph : kPhases) {
    const FlexibleJointModel& fm = models->model(ph);
    ReducedPlant p(models);
    const InitialState s = moving_state(fm, ph, rng);
    p.reset(s);
    const SensorFrame& f = p.sensors();
    EXPECT_LT((f.q - fm.S * p.q_model()).norm(), 1e-15);
    if (ph != Phase::DS) {
      EXPECT_LT((f.q - s.q).norm(), 1e-15);
      EXPECT_LT((f.qdot - s.qdot).norm(), 1e-15);
    }
    EXPECT_EQ(f.theta, s.theta);
    EXPECT_EQ(f.theta_dot, s.theta_dot);
    EXPECT_LT((f.tau - fm.P.cwiseProduct(f.theta - f.q)).norm(), 1e-12);
    EXPECT_EQ(f.utime, 0);
    EXPECT_EQ(f.seq, 0);
    p.step(Vec6::Zero());
    EXPECT_EQ(p.sensors().utime, 1000);
    EXPECT_EQ(p.sensors().seq, 1);
  }
}

// The FT synthesis: CoP from the FT readings equals the plant's true CoP every tick (DS
// and SS, under a push); at rest the vertical forces carry the weight.
TEST(ReducedPlant, FtReadingsGiveTheTrueCopAndCarryTheWeight) {
  auto models = stock_models();
  const RobotConfig& rc = models->config.robot;
  double max_err = 0.0;
  for (Phase ph : kPhases) {
    ReducedPlant p(models);
    InitialState s;
    s.phase = ph;
    p.reset(s);
    const PlanarModel& m = p.model().rigid;
    const Vec2 sensor = m.base_origin_world +
                        m.frames[m.frame_index(ph == Phase::RSS ? rc.right.ft_sensor : rc.left.ft_sensor)].pos;
    BaselineMotorPd pd(models, ph);
    pd.add_setpoint(0.2, 0.5 * coman::test::fig2_setpoint());
    Push push;
    push.magnitude = 15.0;
    push.start = 0.8;
    push.duration = 0.2;
    p.add_push(push);
    Vec6 V;
    for (int k = 0; k < 7000; ++k) {   // single support settles with a ~1 s mode
      pd.compute(p.sensors(), p.time(), V);
      p.step(V);
      const double cop = coman::test::cop_from_frames(p, sensor, 0.0, sensor, 0.0);
      ASSERT_TRUE(std::isfinite(cop));
      max_err = std::max(max_err, std::abs(cop - p.truth().cop_x));
      if (ph == Phase::LSS) {
        ASSERT_EQ(p.sensors().ft_right.norm(), 0.0);
      } else if (ph == Phase::RSS) {
        ASSERT_EQ(p.sensors().ft_left.norm(), 0.0);
      }
    }
    ASSERT_FALSE(p.fallen());
    const SensorFrame& f = p.sensors();
    const double fz = f.ft_left[2] + f.ft_right[2];
    const double w = m.total_mass * m.gravity;
    std::printf("[%s] at rest: sum fz = %.9f N, weight %.9f N; CoP %.5f m, CoM x %.5f m\n",
                phase_name(ph), fz, w, p.truth().cop_x, p.truth().com[0]);
    EXPECT_NEAR(fz, w, 1e-6 * w);
    EXPECT_NEAR(p.truth().cop_x, p.truth().com[0], 1e-5);   // static: CoP under the CoM
    if (ph == Phase::DS) {
      EXPECT_EQ(f.ft_left, f.ft_right);   // equal split
    }
  }
  std::printf("max |CoP(FT) - CoP(true)| = %.3e m\n", max_err);
  EXPECT_LT(max_err, 1e-12);
}

// Independent check of the synthesised ground reaction: it equals the rate of change of
// the total linear and angular momentum minus gravity and the push (central differences
// over one tick of an RK4 run at 0.1 ms).
TEST(ReducedPlant, GroundReactionIsTheMomentumRate) {
  auto models = stock_models();
  for (Phase ph : kPhases) {
    PlantOptions o;
    o.integrator = Integrator::RK4;
    o.io_period = 1e-4;
    o.internal_step = 2.5e-5;
    ReducedPlant p(models, o);
    InitialState s;
    s.phase = ph;
    s.qdot << 0.4, -0.3, 0.5, -0.2, 0.6, -0.4;
    p.reset(s);
    Push push;
    push.magnitude = 12.0;
    push.direction = Vec2(1.0, -0.3);
    push.start = -1.0;
    push.duration = 100.0;
    p.add_push(push);
    const PlanarModel& m = p.model().rigid;
    PlanarData d(m);
    auto momenta = [&](Vec2& lin, double& ang) {   // about the world origin
      forward_velocities(m, d, p.q_model(), p.v_model());
      lin.setZero();
      ang = 0.0;
      for (int i = 0; i < m.nq; ++i) {
        const PlanarBody& b = m.bodies[i];
        lin += b.mass * d.com_vel[i];
        ang += b.mass * (d.com[i][1] * d.com_vel[i][0] - d.com[i][0] * d.com_vel[i][1]) +
               b.inertia * d.omega[i];
      }
    };
    Vec6 V = Vec6::Constant(3.0);
    Vec2 l0, l1, l2;
    double a0, a1, a2;
    p.step(V);
    momenta(l0, a0);
    p.step(V);
    momenta(l1, a1);
    const PlantTruth t1 = p.truth();
    const SensorFrame f1 = p.sensors();
    Vec2 com1 = t1.com;
    p.step(V);
    momenta(l2, a2);
    const double h = p.io_period();
    const Vec2 dl = (l2 - l0) / (2 * h);
    const double da = (a2 - a0) / (2 * h);
    // External forces: ground + gravity + push.
    const Vec2 F = t1.left.force + t1.right.force;
    const double M = m.total_mass, g = m.gravity;
    const Vec2 Fp = 12.0 * Vec2(1.0, -0.3).normalized();
    const Vec2 ext = F + Fp + Vec2(0.0, -M * g);
    EXPECT_LT((dl - ext).norm(), 1e-5 * M * g) << phase_name(ph) << ": " << dl.transpose() << " vs " << ext.transpose();
    // Moments about the origin: ground (from the FT wrench, sensor at S), gravity, push.
    const int sf = m.frame_index(ph == Phase::RSS ? models->config.robot.right.ft_sensor
                                                  : models->config.robot.left.ft_sensor);
    const Vec2 S = m.base_origin_world + m.frames[sf].pos;
    const Wrench w = ph == Phase::DS ? Wrench(f1.ft_left + f1.ft_right)
                                     : (ph == Phase::LSS ? f1.ft_left : f1.ft_right);
    const double tau_ground = moment_at(Vec2(w[0], w[2]), w[4], S, Vec2::Zero());
    const double tau_grav = g * M * com1[0];   // (c x (0, -M g))_y = M g c_x
    forward_kinematics(m, d, p.q_model());
    const double tau_push = moment_at(Fp, 0.0, t1.upper_body_pos + rotate(t1.upper_body_pitch, push.point),
                                      Vec2::Zero());
    const double ext_m = tau_ground + tau_grav + tau_push;
    std::printf("[%s] dL/dt = (%.5f, %.5f) N vs %.5f, %.5f; dH/dt = %.5f Nm vs %.5f\n",
                phase_name(ph), dl[0], dl[1], ext[0], ext[1], da, ext_m);
    EXPECT_NEAR(da, ext_m, 1e-4 * (1.0 + std::abs(ext_m))) << phase_name(ph);
  }
}

// A much larger push makes the (bolted) reduced robot leave its pitch bounds: the fall is
// reported and step() becomes a no-op; a small push does not.
TEST(ReducedPlant, LargePushIsAFallAndThePlantStops) {
  auto models = stock_models();
  for (double magnitude : {10.0, 400.0}) {
    ReducedPlant p(models);
    BaselineMotorPd pd(models);
    Push push;
    push.magnitude = magnitude;
    push.start = 0.1;
    push.duration = 0.3;
    p.add_push(push);
    Vec6 V;
    for (int k = 0; k < 1500; ++k) {
      pd.compute(p.sensors(), p.time(), V);
      p.step(V);
    }
    if (magnitude < 100.0) {
      EXPECT_FALSE(p.fallen());
      continue;
    }
    ASSERT_TRUE(p.fallen());
    EXPECT_TRUE(p.truth().fallen);
    EXPECT_EQ(p.truth().fall_reason, FallReason::PitchAbove);
    EXPECT_GT(p.truth().fall_time, 0.1);
    const SensorFrame before = p.sensors();
    const double t = p.time();
    p.step(V);
    p.step(Vec6::Constant(24.0));
    EXPECT_EQ(p.time(), t);
    EXPECT_TRUE(coman::test::bit_equal(before, p.sensors()));
    EXPECT_TRUE(p.truth().fallen);
    std::printf("[push %.0f N for 0.3 s] fall at t = %.3f s: %s (pitch %.3f rad)\n", magnitude,
                p.truth().fall_time, fall_reason_name(p.truth().fall_reason),
                p.truth().upper_body_pitch);
  }
}

}  // namespace

// Issue 10, item 9: with the link friction 1.5 x Table 3 the default 1 ms velocity-Verlet
// step diverged (c h = 1.11 on the swing ankle: beyond the explicit scheme's stable range)
// and the daemon then ran on a non-finite plant.  The plant now takes enough substeps for
// the models it is given, and refuses an explicit step outside the stable range.  Check
// on the passive robot (0 V, so the stored energy can only fall: friction and the motors'
// damping dissipate, nothing supplies power): single support, the swing ankle kicked.
TEST(ReducedPlant, StepStaysStableForTheFrictionTheConfigAccepts) {
  for (double scale : {1.0, 1.5, 4.0}) {
    ComanConfig cfg = load_coman_config(coman::test::source_path("config/coman.yaml"));
    cfg.sea.N *= scale;
    auto models = build_coman_models(cfg, load_urdf(cfg.robot.urdf_path));
    const StiffRates r = stiff_rates(*models);
    PlantOptions o;
    o.fall = coman::test::no_fall();
    ReducedPlant p(models, o);
    std::printf("[N x %.1f] friction rate %.1f /s, spring frequency %.1f rad/s: %d substep(s) of %.3g ms, c h = %.3f\n",
                scale, r.damping, r.omega, p.substeps(), 1e3 * p.internal_step(), r.damping * p.internal_step());
    EXPECT_LE(r.damping * p.internal_step(), kMaxDampingStep);
    if (scale == 1.0) {
      EXPECT_EQ(p.substeps(), 1);   // the stock robot keeps its 1 ms step
    }
    InitialState s;
    s.phase = Phase::LSS;
    s.qdot[kRA] = 2.0;
    p.reset(s);
    double e_prev = p.energy(), e_max_rise = 0.0;
    for (int k = 0; k < 2000; ++k) {
      p.step(Vec6::Zero());
      const double e = p.energy();
      ASSERT_TRUE(std::isfinite(e)) << "N x " << scale << " at tick " << k;
      e_max_rise = std::max(e_max_rise, e - e_prev);
      e_prev = e;
    }
    EXPECT_FALSE(p.fallen());
    // Integration error may lend a little energy per step, not grow it.
    EXPECT_LT(e_max_rise, 1e-3) << "N x " << scale;
    if (scale > 1.0) {
      PlantOptions fixed = o;
      fixed.internal_step = 1e-3;
      EXPECT_THROW(ReducedPlant(models, fixed), OptionsError) << "N x " << scale;
    }
  }
}
