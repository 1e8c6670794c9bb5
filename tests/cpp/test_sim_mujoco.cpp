// The MuJoCo plant (mujoco_plant.hpp): standing statics and FT sensors, the cross-check
// against the contact and reduced plants on the Fig. 2 step (docs/sim.md prints these with
// build/python/tests/cpp/test_sim_mujoco), pushes and falls, and its error paths.
// Determinism, save/restore and allocation-free stepping are in test_sim_common and
// test_sim_no_alloc, which run every plant of the registry.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>

#include "coman/sim/mujoco_plant.hpp"
#include "sim_test_support.hpp"

using namespace coman;
using namespace coman::sim;
using coman::test::stock_models;

namespace {

// Fig. 2 step as in ContactPlant.StepResponseAgreesWithReducedDs (ankle -0.3, knee +0.3,
// hip +0.3: the variant the free-footed plants survive), baseline motor PD, 3 s.
SimulationLog fig2_step(Plant& p) {
  BaselineMotorPd pd(p.models_ptr());
  pd.add_setpoint(0.2, coman::test::fig2_setpoint());
  return simulate(p, pd, 3.0);
}

double rms(const Eigen::MatrixXd& d) { return std::sqrt(d.array().square().mean()); }

TEST(MujocoPlant, StandingCarriesTheWeightAndTheFtSensorsGiveTheCop) {
  auto models = stock_models();
  MujocoPlant p(models);
  EXPECT_NE(p.model_path().find("coman_sagittal_mujoco.xml"), std::string::npos);
  EXPECT_EQ(p.internal_step(), 1e-3);
  BaselineMotorPd pd(models);
  pd.add_setpoint(0.0, Vec6::Zero());
  simulate(p, pd, 1.0);
  ASSERT_FALSE(p.fallen());
  const PlantTruth& t = p.truth();
  const double weight = p.models().ds.rigid.total_mass * models->config.robot.gravity;
  const double fz = t.left.force[1] + t.right.force[1];
  const SensorFrame& s = p.sensors();
  // The FT frames' world poses (0.065 m below the ankle, the foot's pitch): the sensor reads
  // the ground wrench about its own origin, so the CoP from the readings is the true one.
  auto sensor = [&](const FootTruth& f) -> Vec2 { return f.sole + rotate(f.pitch, Vec2(0.0, -0.003)); };
  const FootCop l = cop_from_ft(s.ft_left, sensor(t.left), t.left.pitch);
  const FootCop r = cop_from_ft(s.ft_right, sensor(t.right), t.right.pitch);
  const double cop_ft = combined_cop(l, r);
  std::printf("MuJoCo plant standing 1 s: sum F_z = %.4f N (weight %.4f), %d contacts, CoP(FT) - CoP(true) = "
              "%.2e m, CoP - CoM x = %.2e m, sole z %.3e / %.3e m\n",
              fz, weight, p.active_contacts(), cop_ft - t.cop_x, t.cop_x - t.com[0], t.left.sole[1],
              t.right.sole[1]);
  EXPECT_NEAR(fz, weight, 1e-3 * weight);
  EXPECT_EQ(t.phase, Phase::DS);
  EXPECT_TRUE(t.left.heel && t.left.toe && t.right.heel && t.right.toe);
  EXPECT_NEAR(cop_ft, t.cop_x, 1e-9);
  EXPECT_NEAR(t.cop_x, t.com[0], 1e-3);
  EXPECT_TRUE(t.cop_in_support);
}

// Link-model errors (--plant-model-error, the imperfections' mass / CoM / inertia draws) reach
// the MJCF's bodies: standing, the ground carries the perturbed robot's weight (MuJoCo's own
// contact forces) and the CoM (MuJoCo's subtree CoM) sits where the contact plant, which
// integrates the perturbed coman_core models, has it; neither is the nominal robot's.
TEST(MujocoPlant, LinkModelErrorsMoveItsMassesAndCoMsAsTheContactPlants) {
  auto models = stock_models();
  auto stand = [&](const std::string& kind, const Imperfections& imp) {
    PlantOptions o;
    o.imperfections = imp;
    auto p = make_plant(kind, models, o);
    BaselineMotorPd pd(models);
    pd.add_setpoint(0.0, Vec6::Zero());
    simulate(*p, pd, 1.0);
    EXPECT_FALSE(p->fallen()) << kind;
    const PlantTruth& t = p->truth();
    return std::pair<double, double>(t.left.force[1] + t.right.force[1], t.com[0]);
  };
  Imperfections none, sys, drawn = paper_like(3);
  sys.mass_bias = 0.1;
  sys.com_bias = 0.01;
  const double g = models->config.robot.gravity, m0 = models->ds.rigid.total_mass;
  const auto [fz0, x0] = stand("mujoco", none);
  for (const Imperfections& imp : {sys, drawn}) {
    const auto [fzm, xm] = stand("mujoco", imp);
    const auto [fzc, xc] = stand("contact", imp);
    const double m = perturbed_models(models, imp)->ds.rigid.total_mass;
    std::printf("standing 1 s, mass_bias %.2f com_bias %.3f mass_std %.2f: sum F_z MuJoCo %.3f N, contact %.3f N, "
                "weight %.3f N (nominal %.3f); CoM x MuJoCo %.2f mm, contact %.2f mm (nominal %.2f)\n",
                imp.mass_bias, imp.com_bias, imp.mass_std, fzm, fzc, m * g, m0 * g, 1e3 * xm, 1e3 * xc, 1e3 * x0);
    EXPECT_NEAR(fzm, m * g, 1e-3 * m * g);
    EXPECT_NEAR(fzm, fzc, 2e-3 * fzc);
    EXPECT_NEAR(xm, xc, 0.5e-3);
  }
  const auto [fzs, xs] = stand("mujoco", sys);
  EXPECT_GT(fzs, 1.09 * fz0);
  EXPECT_GT(std::abs(xs - x0), 5e-3);   // the CoMs 10 mm forward move the whole CoM
}

TEST(MujocoPlant, Fig2StepAgreesWithTheContactPlant) {
  auto models = stock_models();
  ContactPlant c(models);
  MujocoPlant m(models);
  PlantOptions ro;
  ro.integrator = Integrator::RK4;
  ReducedPlant r(models, ro);
  const SimulationLog lc = fig2_step(c), lm = fig2_step(m), lr = fig2_step(r);
  ASSERT_FALSE(c.fallen());
  ASSERT_FALSE(m.fallen());
  ASSERT_EQ(lc.rows, lm.rows);
  const double rms_cm = rms(lc.q - lm.q), max_cm = (lc.q - lm.q).cwiseAbs().maxCoeff();
  const double rms_rm = rms(lr.q - lm.q), max_rm = (lr.q - lm.q).cwiseAbs().maxCoeff();
  const double rms_rc = rms(lr.q - lc.q), max_rc = (lr.q - lc.q).cwiseAbs().maxCoeff();
  const double pitch_cm = (lc.upper_body.col(2) - lm.upper_body.col(2)).cwiseAbs().maxCoeff();
  std::printf("Fig. 2 step, 3 s, joint differences (RMS over ticks and joints / max): contact vs mujoco "
              "%.2f / %.2f mrad; reduced vs mujoco %.2f / %.2f mrad; reduced vs contact %.2f / %.2f mrad; "
              "upper-body pitch contact vs mujoco max %.2f mrad; CoP at rest %.2f / %.2f / %.2f mm "
              "(reduced / contact / mujoco)\n",
              1e3 * rms_cm, 1e3 * max_cm, 1e3 * rms_rm, 1e3 * max_rm, 1e3 * rms_rc, 1e3 * max_rc,
              1e3 * pitch_cm, 1e3 * lr.cop_x[lr.rows - 1], 1e3 * lc.cop_x[lc.rows - 1],
              1e3 * lm.cop_x[lm.rows - 1]);
  EXPECT_LT(rms_cm, 5e-3);   // the bound: contact vs MuJoCo within 5 mrad RMS
  for (int i = 0; i < 6; ++i) EXPECT_NEAR(lm.q(lm.rows - 1, i), coman::test::fig2_setpoint()[i], 2e-3);
}

TEST(MujocoPlant, DefaultStepIsCloseToAFineOne) {
  // The default internal step (1 ms, one MuJoCo step per I/O tick) against 0.1 ms on the
  // Fig. 2 step: what the coarser step costs in accuracy, beside the contact plant's
  // difference from MuJoCo.
  auto models = stock_models();
  PlantOptions fine;
  fine.internal_step = 1e-4;
  MujocoPlant f(models, fine), m(models);
  const SimulationLog lf = fig2_step(f), lm = fig2_step(m);
  const double d_rms = rms(lm.q - lf.q), d_max = (lm.q - lf.q).cwiseAbs().maxCoeff();
  std::printf("MuJoCo plant, Fig. 2 step: 1 ms (default) vs 0.1 ms: RMS %.3f mrad, max %.3f mrad\n", 1e3 * d_rms,
              1e3 * d_max);
  EXPECT_LT(d_rms, 0.5e-3);
  EXPECT_LT(d_max, 3e-3);
}

TEST(MujocoPlant, PushesMoveTheRobotAndABigOneTipsItOver) {
  auto models = stock_models();
  auto run = [&](Plant& p, double force) {
    Push push;
    push.magnitude = force;
    push.start = 0.3;
    push.duration = 0.15;
    push.point = Vec2(0.0, 0.2);
    p.add_push(push);
    BaselineMotorPd pd(models);
    pd.add_setpoint(0.0, Vec6::Zero());
    return simulate(p, pd, 1.5);
  };
  ContactPlant c(models);
  MujocoPlant m(models);
  const SimulationLog lc = run(c, 25.0), lm = run(m, 25.0);
  ASSERT_FALSE(m.fallen());
  const double peak_c = lc.upper_body.col(0).maxCoeff() - lc.upper_body(0, 0);
  const double peak_m = lm.upper_body.col(0).maxCoeff() - lm.upper_body(0, 0);
  std::printf("25 N push 0.15 s at 0.2 m above the hip: upper body forward by %.2f mm (contact) / %.2f mm "
              "(mujoco)\n", 1e3 * peak_c, 1e3 * peak_m);
  EXPECT_GT(peak_m, 1e-3);   // the push acts
  EXPECT_NEAR(peak_m, peak_c, 0.3 * peak_c);
  MujocoPlant big(models);
  run(big, 150.0);
  std::printf("150 N push: mujoco plant falls at %.3f s (%s)\n", big.truth().fall_time,
              fall_reason_name(big.truth().fall_reason));
  ASSERT_TRUE(big.fallen());
  EXPECT_EQ(big.truth().fall_reason, FallReason::PitchAbove);   // tipped forwards
  const double t_fall = big.time();
  big.step(Vec6::Zero());
  EXPECT_EQ(big.time(), t_fall);   // a fallen plant does not advance
}

TEST(MujocoPlant, ModelAndJointMapErrorsNameWhatIsWrong) {
  auto models = stock_models();
  PlantOptions o;
  o.mujoco.model = "/nonexistent/robot.xml";
  try {
    MujocoPlant p(models, o);
    FAIL() << "a missing model must be refused";
  } catch (const OptionsError& e) {
    EXPECT_NE(std::string(e.what()).find("PlantOptions.mujoco.model = '/nonexistent/robot.xml'"), std::string::npos)
        << e.what();
  }
  o = PlantOptions{};
  o.mujoco.joint_map = "l_knee_pitch=left_knee";
  try {
    MujocoPlant p(models, o);
    FAIL() << "a joint the model does not have must be refused";
  } catch (const OptionsError& e) {
    EXPECT_NE(std::string(e.what()).find("no hinge joint 'left_knee' for drive l_knee_pitch"), std::string::npos)
        << e.what();
  }
  o.mujoco.joint_map = "elbow=l_knee_pitch";
  EXPECT_THROW(MujocoPlant(models, o), OptionsError);
  o = PlantOptions{};
  o.integrator = Integrator::RK4;
  EXPECT_THROW(MujocoPlant(models, o), OptionsError);
  // A map naming the drives' own joints is the default model.
  o = PlantOptions{};
  o.mujoco.joint_map = "l_ankle_pitch=l_ankle_pitch,r_hip_pitch=r_hip_pitch";
  EXPECT_NO_THROW(MujocoPlant(models, o));
  // The registry builds it by name, and names the plants when the name is wrong.
  EXPECT_STREQ(make_plant("mujoco", models)->name(), "mujoco");
  try {
    make_plant("mujoko", models);
    FAIL();
  } catch (const OptionsError& e) {
    EXPECT_NE(std::string(e.what()).find("expected one of: reduced, contact, mujoco"), std::string::npos) << e.what();
  }
}

}  // namespace
