// What both plants share: options validation, bitwise determinism, save/restore, the
// sensor model (noise, quantisation, one-tick delay), voltage saturation, the run loop.
#include <gtest/gtest.h>

#include <cstdio>

#include "sim_test_support.hpp"

using namespace coman;
using namespace coman::sim;
using coman::test::stock_models;

namespace {

const char* const kKinds[] = {"reduced", "contact", "mujoco"};

std::string message_of(const PlantOptions& o) {
  try {
    validate(o);
  } catch (const OptionsError& e) {
    return e.what();
  }
  return "";
}

TEST(PlantOptions, DefaultsAreValidAndErrorsNameTheField) {
  EXPECT_EQ(message_of(PlantOptions{}), "");
  PlantOptions o;
  o.io_period = 0.0;
  EXPECT_NE(message_of(o).find("PlantOptions.io_period = 0: must be > 0"), std::string::npos) << message_of(o);
  o = PlantOptions{};
  o.internal_step = 3e-4;
  EXPECT_NE(message_of(o).find("PlantOptions.internal_step = 0.0003: must divide io_period"),
            std::string::npos) << message_of(o);
  o.internal_step = 2e-3;
  EXPECT_NE(message_of(o).find("must not exceed io_period"), std::string::npos) << message_of(o);
  o = PlantOptions{};
  o.sensors.noise_std.force = -1.0;
  EXPECT_NE(message_of(o).find("sensors.noise_std.force = -1: must be >= 0"), std::string::npos);
  o = PlantOptions{};
  o.fall.pitch_min = 1.0;
  EXPECT_NE(message_of(o).find("fall.pitch_min = 1: must be below fall.pitch_max"), std::string::npos);
  o = PlantOptions{};
  o.contact.toe_x = -0.1;
  EXPECT_NE(message_of(o).find("contact.heel_x = -0.05: must be behind contact.toe_x"), std::string::npos);
  o = PlantOptions{};
  o.contact.stiffness = std::nan("");
  EXPECT_NE(message_of(o).find("contact.stiffness = nan: must be finite"), std::string::npos);
  // Plants validate too; the contact plant has no velocity Verlet.
  o = PlantOptions{};
  o.integrator = Integrator::Verlet;
  EXPECT_THROW(ContactPlant(stock_models(), o), OptionsError);
  EXPECT_NO_THROW(ReducedPlant(stock_models(), o));
  o.io_period = -1.0;
  EXPECT_THROW(ReducedPlant(stock_models(), o), OptionsError);
  // Default internal steps adapt to any period: the largest that divides it.
  o = PlantOptions{};
  o.io_period = 1.0 / 300.0;
  EXPECT_EQ(ReducedPlant(stock_models(), o).substeps(), 4);
  EXPECT_EQ(ContactPlant(stock_models(), o).substeps(), 17);   // ceil(3.33 ms / 0.2 ms)
  EXPECT_NEAR(ContactPlant(stock_models(), o).internal_step() * 17, o.io_period, 1e-15);
  o.io_period = 2e-3;
  EXPECT_EQ(ReducedPlant(stock_models(), o).substeps(), 2);
}

TEST(Plant, InputsAreValidated) {
  for (const std::string k : kKinds) {
    auto p = make_plant(k, stock_models());
    EXPECT_THROW(p->step(Vec6::Constant(std::nan(""))), OptionsError);
    Push bad;
    bad.direction = Vec2::Zero();
    EXPECT_THROW(p->add_push(bad), OptionsError);
    bad = Push{};
    bad.duration = -1.0;
    EXPECT_THROW(p->add_push(bad), OptionsError);
    for (int i = 0; i < kMaxPushes; ++i) p->add_push(Push{});
    EXPECT_THROW(p->add_push(Push{}), OptionsError);
    p->clear_pushes();
    EXPECT_EQ(p->num_pushes(), 0);
    InitialState s;
    s.q[0] = std::nan("");
    EXPECT_THROW(p->reset(s), OptionsError);
    const auto other = make_plant(k == "contact" ? "reduced" : "contact",
                                  stock_models());
    EXPECT_THROW(p->restore(other->save()), OptionsError);
  }
  ReducedPlant r(stock_models());
  EXPECT_THROW(r.perturb_velocity(Vec6::Zero(), Vec3(1.0, 0.0, 0.0)), OptionsError);
}

TEST(Plant, VoltagesSaturateAtTheConfigLimit) {
  for (const std::string k : kKinds) {
    auto p = make_plant(k, stock_models());
    p->step(Vec6::Constant(100.0));
    EXPECT_EQ(p->truth().volts, Vec6::Constant(24.0));
    p->step(Vec6::Constant(-30.0));
    EXPECT_EQ(p->truth().volts, Vec6::Constant(-24.0));
  }
}

// A run that exercises everything: set-point step, push, noise, phase switches (reduced).
SimulationLog busy_run(Plant& p, double duration, bool switch_phases) {
  auto models = p.models_ptr();
  BaselineMotorPd pd(models);
  pd.add_setpoint(0.05, 0.5 * coman::test::fig2_setpoint());
  Push push;
  push.magnitude = 15.0;
  push.start = 0.1;
  push.duration = 0.05;
  p.add_push(push);
  const auto ticks = static_cast<int>(std::lround(duration / p.io_period()));
  SimulationLog log;
  log.resize(ticks + 1);
  log.record(0, p, p.energy());
  Vec6 V;
  for (int k = 0; k < ticks; ++k) {
    if (switch_phases && k == ticks / 3) p.set_phase(Phase::LSS);
    if (switch_phases && k == 2 * ticks / 3) p.set_phase(Phase::DS);
    pd.compute(p.sensors(), p.time(), V);
    log.volts.row(k) = V.transpose();
    p.step(V);
    log.record(k + 1, p, p.energy());
  }
  return log;
}

bool bit_equal(const SimulationLog::Mat& a, const SimulationLog::Mat& b) {
  return a.rows() == b.rows() && a.cols() == b.cols() &&
         std::memcmp(a.data(), b.data(), sizeof(double) * a.size()) == 0;
}

bool logs_bit_equal(const SimulationLog& a, const SimulationLog& b) {
  return bit_equal(a.q, b.q) && bit_equal(a.qdot, b.qdot) && bit_equal(a.theta, b.theta) &&
         bit_equal(a.theta_dot, b.theta_dot) && bit_equal(a.tau, b.tau) &&
         bit_equal(a.ft_left, b.ft_left) && bit_equal(a.ft_right, b.ft_right) &&
         bit_equal(a.com, b.com) && bit_equal(a.upper_body, b.upper_body) &&
         std::memcmp(a.energy.data(), b.energy.data(), sizeof(double) * a.energy.size()) == 0;
}

// Same inputs, same plant configuration: bit-identical outputs (two plant objects).
TEST(Plant, SameInputsGiveBitIdenticalOutputs) {
  for (const std::string k : kKinds) {
    PlantOptions o;
    o.sensors.noise = true;
    o.sensors.quantise = true;
    auto a = make_plant(k, stock_models(), o);
    auto b = make_plant(k, stock_models(), o);
    const SimulationLog la = busy_run(*a, 0.6, k == "reduced");
    const SimulationLog lb = busy_run(*b, 0.6, k == "reduced");
    EXPECT_TRUE(logs_bit_equal(la, lb)) << k;
    EXPECT_GT((la.q.row(la.rows - 1) - la.q.row(0)).norm(), 0.05);   // it moved
  }
}

// save() in the middle of a run, restore() later (after the plant went elsewhere): the rest
// of the trajectory is reproduced bit for bit, noise and delay line included.
TEST(Plant, SaveRestoreReproducesATrajectoryBitwise) {
  for (const std::string k : kKinds) {
    PlantOptions o;
    o.sensors.noise = true;
    o.sensors.delay_one_tick = true;
    auto p = make_plant(k, stock_models(), o);
    busy_run(*p, 0.15, false);
    const PlantState saved = p->save();
    const SimulationLog first = busy_run(*p, 0.3, k == "reduced");
    busy_run(*p, 0.2, false);   // wander off
    p->restore(saved);
    const SimulationLog second = busy_run(*p, 0.3, k == "reduced");
    EXPECT_TRUE(logs_bit_equal(first, second)) << k;
  }
}

// Sensor model: off by default (the frame is the truth); noise is seeded, zero-mean with
// the configured spread, and independent of how often the frame is read; quantisation
// rounds to the step; the delay reports the previous tick's values.
TEST(SensorModel, NoiseQuantisationDelay) {
  auto models = stock_models();
  PlantOptions clean;
  ReducedPlant ref(models, clean);
  PlantOptions noisy;
  noisy.sensors.noise = true;
  noisy.sensors.seed = 7;
  ReducedPlant a(models, noisy), b(models, noisy);
  noisy.sensors.seed = 8;
  ReducedPlant c(models, noisy);
  const int n = 4000;
  Eigen::MatrixXd dq(n, 6), dfz(n, 1);
  bool same_ab = true, same_ac = true;
  for (int k = 0; k < n; ++k) {
    for (ReducedPlant* p : {&ref, &a, &b, &c}) p->step(Vec6::Zero());
    if (k % 3 == 0) (void)b.sensors();   // reading more often changes nothing
    dq.row(k) = (a.sensors().q - ref.sensors().q).transpose();
    dfz(k, 0) = a.sensors().ft_left[2] - ref.sensors().ft_left[2];
    same_ab = same_ab && coman::test::bit_equal(a.sensors(), b.sensors());
    same_ac = same_ac && a.sensors().q == c.sensors().q;
  }
  EXPECT_TRUE(same_ab);
  EXPECT_FALSE(same_ac);
  const SensorNoise sd;
  for (int i = 0; i < 6; ++i) {
    const double mean = dq.col(i).mean();
    const double std = std::sqrt((dq.col(i).array() - mean).square().mean());
    EXPECT_NEAR(std, sd.q, 0.05 * sd.q) << "drive " << i;
    EXPECT_NEAR(mean, 0.0, 5.0 * sd.q / std::sqrt(n));
  }
  const double fstd = std::sqrt(dfz.array().square().mean());
  std::printf("noise: q std %.3e (set %.1e), fz std %.3f N (set %.2f)\n",
              std::sqrt(dq.col(0).array().square().mean()), sd.q, fstd, sd.force);
  EXPECT_NEAR(fstd, sd.force, 0.05 * sd.force);
  // The truth is not affected by the sensor noise.
  EXPECT_EQ(a.truth().cop_x, ref.truth().cop_x);

  PlantOptions quant;
  quant.sensors.quantise = true;
  ReducedPlant qp(models, quant);
  qp.reset(InitialState{});
  for (int k = 0; k < 200; ++k) qp.step(Vec6::Constant(1.0));
  const SensorQuantisation& qs = quant.sensors.quantisation;
  for (int i = 0; i < 6; ++i) {
    EXPECT_NEAR(qp.sensors().q[i] / qs.q, std::round(qp.sensors().q[i] / qs.q), 1e-9);
    EXPECT_NEAR(qp.sensors().theta[i] / qs.theta, std::round(qp.sensors().theta[i] / qs.theta), 1e-6);
  }
  EXPECT_NEAR(qp.sensors().ft_left[2] / qs.force, std::round(qp.sensors().ft_left[2] / qs.force), 1e-6);

  PlantOptions delayed;
  delayed.sensors.delay_one_tick = true;
  for (const std::string k : kKinds) {
    auto d = make_plant(k, models, delayed);
    auto u = make_plant(k, models, clean);
    SensorFrame prev = u->sensors();
    EXPECT_TRUE(coman::test::bit_equal(d->sensors(), prev));   // at reset: the reset sample
    for (int i = 0; i < 50; ++i) {
      d->step(Vec6::Constant(2.0));
      u->step(Vec6::Constant(2.0));
      SensorFrame expect = prev;
      expect.utime = u->sensors().utime;
      expect.seq = u->sensors().seq;
      ASSERT_TRUE(coman::test::bit_equal(d->sensors(), expect)) << k << " tick " << i;
      prev = u->sensors();
    }
  }
}

// The run loop: rows, times, volts rows, the open-loop sources, early stop at a fall.
TEST(Simulate, LogAndOpenLoopSources) {
  auto models = stock_models();
  ReducedPlant p(models);
  VoltageTable::Table rows(3, 6);
  rows << Eigen::RowVectorXd::Constant(6, 1.0), Eigen::RowVectorXd::Constant(6, 2.0),
      Eigen::RowVectorXd::Constant(6, 3.0);
  VoltageTable table(rows);
  const SimulationLog log = simulate(p, table, 0.01);
  ASSERT_EQ(log.rows, 11);
  EXPECT_DOUBLE_EQ(log.t[10], 0.01);
  EXPECT_EQ(log.volts(0, 0), 1.0);
  EXPECT_EQ(log.volts(2, 0), 3.0);
  EXPECT_EQ(log.volts(9, 0), 3.0);   // last row held
  EXPECT_TRUE(std::isnan(log.volts(10, 0)));
  VoltageFunction f([](double t) { return Vec6(Vec6::Constant(100.0 * t)); });
  ReducedPlant p2(models);
  const SimulationLog l2 = simulate(p2, f, 0.005);
  EXPECT_NEAR(l2.volts(3, 0), 0.3, 1e-12);
  // Open loop with a large constant voltage: the robot falls and the run stops there.
  VoltageFunction hard([](double) { return Vec6(Vec6::Constant(24.0)); });
  ContactPlant c(models);
  const SimulationLog l3 = simulate(c, hard, 5.0);
  EXPECT_TRUE(c.fallen());
  EXPECT_LT(l3.rows, 5001);
  EXPECT_EQ(l3.fallen[l3.rows - 1], 1);
  EXPECT_NE(l3.fall_reason, 0);
}

}  // namespace
