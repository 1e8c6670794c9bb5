// Plant imperfections (imperfections.hpp, docs/sim.md "Imperfections"): each does what it
// says, on both plants, and the integrators stay stable with the paper-like preset.
#include <gtest/gtest.h>

#include <cstdio>

#include "coman/sim/imperfections.hpp"
#include "sim_test_support.hpp"

using namespace coman;
using namespace coman::sim;
using coman::test::stock_models;

namespace {

const char* const kKinds[] = {"reduced", "contact", "mujoco"};   // every registered plant

std::string message_of(const Imperfections& i) {
  try {
    validate(i);
  } catch (const OptionsError& e) {
    return e.what();
  }
  return "";
}

TEST(Imperfections, PresetsAreValidAndErrorsNameTheField) {
  EXPECT_EQ(message_of(Imperfections{}), "");
  EXPECT_EQ(message_of(paper_like(7)), "");
  EXPECT_EQ(paper_like(7).seed, 7u);
  Imperfections i = paper_like(1);
  i.stiction_min_V = 1.5;
  EXPECT_NE(message_of(i).find("PlantOptions.imperfections.stiction_min_V = 1.5: must not exceed stiction_max_V"),
            std::string::npos) << message_of(i);
  i = paper_like(1);
  i.torque_drop = 0.5;
  EXPECT_NE(message_of(i).find("imperfections.torque_drop = 0.5"), std::string::npos) << message_of(i);
  i = paper_like(1);
  i.delay_max = 0.5e-3;
  EXPECT_NE(message_of(i).find("delay_min"), std::string::npos) << message_of(i);
  try {
    imperfections_preset("robot-like", 1);
    FAIL() << "unknown preset accepted";
  } catch (const OptionsError& e) {
    EXPECT_NE(std::string(e.what()).find("unknown preset 'robot-like' (expected none or paper-like)"),
              std::string::npos);
  }
  Imperfections j;
  EXPECT_FALSE(set_imperfection(j, "stiction", 1.0));
  EXPECT_TRUE(set_imperfection(j, "backlash", 1e-3));
  EXPECT_EQ(j.backlash, 1e-3);
  // A plant refuses invalid imperfections with the field's name.
  PlantOptions o;
  o.imperfections.com_std = -1.0;
  EXPECT_THROW(ReducedPlant(stock_models(), o), OptionsError);
}

// The voltage that holds the reset posture: the spring torque over K_VT.
Vec6 holding_volts(const Plant& p) {
  return p.sensors().tau.cwiseQuotient(p.models().config.sea.KVT);
}

// Below the stiction band the motor does not move at all; above it, it does.
TEST(Imperfections, StictionBelowTheBandTheMotorDoesNotMove) {
  for (const std::string k : kKinds) {
    for (double extra : {0.75, 1.25}) {
      for (bool friction : {true, false}) {
        PlantOptions o;
        if (friction) {
          o.imperfections.stiction_min_V = 0.8;   // the paper's band, sec. 5.2
          o.imperfections.stiction_max_V = 1.2;
        }
        auto p = make_plant(k, stock_models(), o);
        InitialState s;
        s.q << -0.1, 0.2, -0.1, -0.1, 0.2, -0.1;
        p->reset(s);
        const Vec6 th0 = p->sensors().theta;
        const Vec6 V = holding_volts(*p) + Vec6::Constant(extra);
        for (int t = 0; t < 300; ++t) p->step(V);
        const double moved = (p->sensors().theta - th0).cwiseAbs().minCoeff();
        std::printf("[%s] friction %s, holding + %.2f V: smallest motor motion in 0.3 s = %.3e rad\n",
                    p->name(), friction ? "on" : "off", extra, moved);
        if (friction && extra < 0.8) {
          EXPECT_EQ((p->sensors().theta - th0).cwiseAbs().maxCoeff(), 0.0) << p->name();
          EXPECT_EQ(p->sensors().theta_dot.cwiseAbs().maxCoeff(), 0.0) << p->name();
        } else {
          EXPECT_GT(moved, 1e-4) << p->name() << " friction " << friction << " +" << extra << " V";
        }
      }
    }
  }
}

// Friction only takes energy out: the passive robot's energy never rises, step by step;
// with stiction the motors end stuck, holding part of the springs' energy (without motor
// friction the motors keep creeping until the springs have relaxed).
TEST(Imperfections, MotorFrictionOnlyDissipates) {
  for (int f = 0; f < 2; ++f) {
    PlantOptions o;
    o.fall = coman::test::no_fall();
    if (f) {
      o.imperfections.stiction_min_V = 0.8;
      o.imperfections.stiction_max_V = 1.2;
    }
    ReducedPlant p(stock_models(), o);
    InitialState s;
    s.q << -0.1, 0.2, -0.1, -0.1, 0.2, -0.1;
    s.motors_at_equilibrium = false;
    s.theta = s.q + Vec6::Constant(0.05);   // wound-up springs, released
    p.reset(s);
    const double e0 = p.energy();
    double e_prev = e0, max_rise = 0.0;
    for (int t = 0; t < 2000; ++t) {
      p.step(Vec6::Zero());
      max_rise = std::max(max_rise, p.energy() - e_prev);
      e_prev = p.energy();
    }
    std::printf("friction %s: E0 = %.4f J, E(2 s) = %.4f J, largest rise in one step %.3e J, |theta_dot| %.3e\n",
                f ? "on" : "off", e0, e_prev, max_rise, p.sensors().theta_dot.cwiseAbs().maxCoeff());
    EXPECT_LE(max_rise, 1e-9 * e0) << "friction " << f;
    EXPECT_LT(e_prev, e0);
    if (f) {
      EXPECT_LT(p.sensors().theta_dot.cwiseAbs().maxCoeff(), 1e-12);
    }
  }
}

TEST(Imperfections, BacklashIsADeadZoneInTheSpring) {
  Imperfections i;
  i.backlash = 2e-3;
  const DriveImperfections d = realise_drives(i, stock_models()->config.sea);
  const Vec6 q = Vec6::Constant(0.3);
  Vec6 th;
  th << 0.3005, 0.2995, 0.301, 0.299, 0.3, 0.3 + 2e-3;
  const Vec6 out = backlash_theta(d, th, q);
  for (int k : {0, 1, 4}) EXPECT_EQ(out[k], q[k]) << k;   // inside the gap: no spring torque
  EXPECT_NEAR(out[2], 0.3 + 0.0, 1e-15);                    // exactly at the edge
  EXPECT_NEAR(out[3], 0.3, 1e-15);
  EXPECT_NEAR(out[5] - q[5], 1e-3, 1e-15);                  // beyond: the deflection less half the gap
  // On a plant: the torque sensor reads zero while the motor is inside the gap.
  PlantOptions o;
  o.imperfections = i;
  for (const std::string k : kKinds) {
    auto p = make_plant(k, stock_models(), o);
    InitialState s;
    s.motors_at_equilibrium = false;
    s.theta = s.q + Vec6::Constant(0.5e-3);
    p->reset(s);
    EXPECT_EQ(p->sensors().tau.cwiseAbs().maxCoeff(), 0.0) << p->name();
  }
}

TEST(Imperfections, TorqueConstantDropsNearSaturation) {
  Imperfections i;
  i.torque_drop = 0.1;
  i.torque_drop_knee = 0.8;
  const DriveImperfections d = realise_drives(i, stock_models()->config.sea);
  Vec6 V;
  V << 5.0, -19.2, 20.0, 24.0, -24.0, 12.0;
  const Vec6 e = effective_volts(d, V);
  EXPECT_EQ(e[0], 5.0);
  EXPECT_EQ(e[1], -19.2);
  EXPECT_EQ(e[5], 12.0);
  EXPECT_NEAR(e[3], 24.0 * 0.9, 1e-12);   // (1 - drop) K_VT at the limit
  EXPECT_NEAR(e[4], -24.0 * 0.9, 1e-12);
  EXPECT_LT(e[2], 20.0);
  // The torque still rises with the voltage all the way to the limit.
  double prev = 0.0;
  for (double v = 0.0; v <= 24.0; v += 0.01) {
    const double x = effective_volts(d, Vec6::Constant(v))[0];
    EXPECT_GE(x, prev);
    prev = x;
  }
}

TEST(Imperfections, ModelErrorsAreSeededAndKeepTheLegsMirrored) {
  auto m0 = stock_models();
  Imperfections i = paper_like(3);
  auto a = perturbed_models(m0, i), b = perturbed_models(m0, i);
  i.seed = 4;
  auto c = perturbed_models(m0, i);
  EXPECT_NE(a.get(), m0.get());
  const double M0 = m0->robot.total_mass(), Ma = a->robot.total_mass();
  std::printf("total mass: model %.4f kg, seed 3 %.4f kg, seed 4 %.4f kg; P[0] %.2f / %.2f / %.2f\n", M0, Ma,
              c->robot.total_mass(), m0->config.sea.P[0], a->config.sea.P[0], c->config.sea.P[0]);
  EXPECT_EQ(Ma, b->robot.total_mass());   // same seed, same robot
  EXPECT_NE(Ma, M0);
  EXPECT_NE(Ma, c->robot.total_mass());
  EXPECT_EQ(a->config.sea.P, b->config.sea.P);
  EXPECT_NE(a->config.sea.P, m0->config.sea.P);
  // The systematic part: masses x 1.1 exactly (what --plant-model-error 0.1,0 does).
  Imperfections sys;
  sys.mass_bias = 0.1;
  EXPECT_NEAR(perturbed_models(m0, sys)->robot.total_mass(), 1.1 * M0, 1e-12);
  // No model error: the controller's own models.
  EXPECT_EQ(perturbed_models(m0, Imperfections{}).get(), m0.get());
  // A plant built with them integrates the perturbed robot.
  PlantOptions o;
  o.imperfections = paper_like(3);
  ContactPlant p(m0, o);
  EXPECT_EQ(p.models().robot.total_mass(), Ma);
}

// The reported frame of tick k is the frame tick k - d would have reported without delay.
TEST(Imperfections, SensorDelayIsWholeIoPeriods) {
  for (const std::string k : kKinds) {
    for (double delay : {1e-3, 2e-3}) {
      PlantOptions o;
      PlantOptions od;
      od.imperfections.delay_min = od.imperfections.delay_max = delay;
      auto p = make_plant(k, stock_models(), o), pd = make_plant(k, stock_models(), od);
      BaselineMotorPd pol(stock_models());
      pol.add_setpoint(0.05, coman::test::fig2_setpoint() * 0.2);
      p->reset(InitialState{});
      pd->reset(InitialState{});
      std::vector<SensorFrame> ref;
      const int d = static_cast<int>(std::lround(delay / 1e-3));
      for (int t = 0; t < 200; ++t) {
        Vec6 V;
        pol.compute(p->sensors(), p->time(), V);
        ref.push_back(p->sensors());
        if (t >= d) {
          EXPECT_EQ(pd->sensors().q, ref[t - d].q) << p->name() << " tick " << t;
          EXPECT_EQ(pd->sensors().ft_left, ref[t - d].ft_left);
          EXPECT_EQ(pd->sensors().seq, t);
        }
        p->step(V);
        pd->step(V);   // the same voltages: the delay is in the sensor path only
      }
    }
  }
}

TEST(Imperfections, FtBiasDriftAndNoise) {
  PlantOptions o;
  o.imperfections.seed = 5;
  o.imperfections.ft_bias_force = 2.0;
  o.imperfections.ft_bias_torque = 0.1;
  o.imperfections.ft_drift_force = 0.2;
  const SensorImperfections si = realise_sensors(o.imperfections, 1e-3, 0.0, 0.0);
  PlantOptions on = o;
  on.imperfections.ft_noise_force = 0.5;
  for (const std::string k : kKinds) {
    auto ideal = make_plant(k, stock_models()), biased = make_plant(k, stock_models(), o),
         noisy = make_plant(k, stock_models(), on);
    BaselineMotorPd pol(stock_models());
    double sum = 0.0, sum2 = 0.0;
    int n = 0;
    for (int t = 0; t < 1000; ++t) {
      Vec6 V;
      pol.compute(ideal->sensors(), ideal->time(), V);
      const Wrench dl = biased->sensors().ft_left - ideal->sensors().ft_left;
      const double tt = t * 1e-3;
      EXPECT_NEAR(dl[2], si.bias_left[2] + si.drift_left[2] * tt, 1e-9) << t;
      EXPECT_NEAR(dl[4], si.bias_left[4], 1e-9);
      EXPECT_EQ(dl[1], 0.0);   // not a sagittal channel
      const double e = noisy->sensors().ft_right[0] - biased->sensors().ft_right[0];
      sum += e;
      sum2 += e * e;
      ++n;
      for (Plant* p : {ideal.get(), biased.get(), noisy.get()}) p->step(V);
    }
    EXPECT_NE(si.bias_left[2], 0.0);
    const double sd = std::sqrt(sum2 / n - (sum / n) * (sum / n));
    std::printf("[%s] FT f_z bias %.3f N, drift %.3f N/s; noise std %.3f N (set 0.5)\n", ideal->name(),
                si.bias_left[2], si.drift_left[2], sd);
    EXPECT_NEAR(sd, 0.5, 0.05);
  }
}

TEST(Imperfections, EncoderQuantisationOfLinkAndMotor) {
  PlantOptions o;
  o.imperfections.encoder_quantisation = true;
  for (const std::string k : kKinds) {
    auto p = make_plant(k, stock_models(), o);
    InitialState s;
    s.q << -0.1, 0.2, -0.1, -0.1, 0.2, -0.1;
    p->reset(s);
    const double qs = o.sensors.quantisation.q, ts = o.sensors.quantisation.theta;
    for (int i = 0; i < 6; ++i) {
      EXPECT_NEAR(std::remainder(p->sensors().q[i], qs), 0.0, 1e-12) << i;
      EXPECT_NEAR(std::remainder(p->sensors().theta[i], ts), 0.0, 1e-12) << i;
      EXPECT_NE(p->sensors().q[i], s.q[i]);   // -0.1 and 0.2 are not multiples of the step
    }
  }
}

// Every imperfection at once, standing under the baseline PD: stable, bit-reproducible,
// and different from the ideal robot.
TEST(Imperfections, PaperLikeStaysStableAndReproducible) {
  for (const std::string k : kKinds) {
    PlantOptions o;
    o.imperfections = paper_like(11);
    Vec6 last[2];
    for (int r = 0; r < 2; ++r) {
      auto p = make_plant(k, stock_models(), o);
      p->reset(InitialState{});
      BaselineMotorPd pol(stock_models());
      pol.add_setpoint(0.2, coman::test::fig2_setpoint() * 0.3);
      for (int t = 0; t < 2000; ++t) {
        Vec6 V;
        pol.compute(p->sensors(), p->time(), V);
        p->step(V);
      }
      EXPECT_FALSE(p->fallen()) << p->name();
      EXPECT_TRUE(p->sensors().all_finite());
      last[r] = p->sensors().q;
    }
    EXPECT_EQ(last[0], last[1]) << k;
  }
}

}  // namespace
