// A fourth controller added in one place (docs/controllers.md, "Adding a controller"): the
// test-only controller below is registered here and nowhere else, and then the gains file,
// the daemon's configuration, its LCM decoding and its loop all take it; switching to it
// over the operator channel is bumpless and its ticks do not allocate.
#include <gtest/gtest.h>

#include "alloc_counter.hpp"
#include "coman/core/controller_registry.hpp"
#include "coman/core/errors.hpp"
#include "coman/gains_update_t.hpp"
#include "coman/operator_command_t.hpp"
#include "daemon_rig.hpp"
#include "inbound.hpp"
#include "inbound_fuzz.hpp"

using namespace coman;
using namespace coman::daemon;

namespace {

// TEST-ONLY: motor PD about the link set-point plus an integral term that makes up for
// gravity and the springs (no model).  It has state, so its activate matters: the integral
// starts where the command it takes over from leaves it.
class MotorPiController final : public JointController {
 public:
  explicit MotorPiController(const ControllerParams& p) : g_(p.gains), sat_(p.saturation), ff_(p.feedforward) {}
  void activate(const Vec6& last_command) override {
    start_ = last_command;
    last_activation = last_command;
    starting_ = true;
    ++activations;
  }
  void update(const SensorFrame& s, const JointReference& r, ControlOutput& out) override {
    out = ControlOutput{};
    const Vec6 pd = g_.K_m1.cwiseProduct(r.q - s.theta) - g_.K_m2.cwiseProduct(s.theta_dot);
    if (starting_) {
      integral_ = start_ - pd;   // the first command is the one taken over
      starting_ = false;
    } else if (s.seq != last_seq_) {
      integral_ += 1e-3 * g_.K_m1.cwiseProduct(r.q - s.q);   // once per frame, however often asked
    }
    last_seq_ = s.seq;
    Vec6 v = pd + integral_;
    out.unsaturated = v;
    out.saturated = sat_.apply(v);
    out.volts = v;
  }
  void set_gains(const PhaseGains& g) override { g_ = g; }
  const PhaseGains& gains() const override { return g_; }
  void set_feedforward(unsigned terms) override { ff_ = terms; }
  unsigned feedforward() const override { return ff_; }
  static inline int activations = 0;
  static inline Vec6 last_activation = Vec6::Zero();

 private:
  PhaseGains g_;
  Saturation sat_;
  unsigned ff_;
  Vec6 start_ = Vec6::Zero(), integral_ = Vec6::Zero();
  bool starting_ = false;
  std::int64_t last_seq_ = -1;
};

constexpr std::int8_t kPiCode = 9;

// The one place the controller is added.
void register_pi() {
  if (find_controller("PI")) return;
  ControllerInfo c;
  c.name = "PI";
  c.code = kPiCode;
  c.description = "TEST-ONLY motor PD + integral";
  c.uses = kUsesKm1 | kUsesKm2;
  c.make = [](const FlexibleJointModel&, const ControllerParams& p) { return std::make_unique<MotorPiController>(p); };
  register_controller(std::move(c));
}

// The stock gains and the PI controller's (A's motor gains) in every phase.
GainSet gains_with_pi(const GainSet& stock) {
  GainSet g = stock;
  for (Phase p : {Phase::DS, Phase::LSS, Phase::RSS}) {
    PhaseGains& pi = g.get(p, "PI");
    pi.K_m1 = stock.get(p, ControllerType::A).K_m1;
    pi.K_m2 = stock.get(p, ControllerType::A).K_m2;
  }
  return g;
}

}  // namespace

TEST(ControllerRegistry, TheRegistryRefusesTakenNamesAndCodes) {
  register_pi();
  ControllerInfo c;
  c.name = "A";
  c.code = 50;
  c.make = [](const FlexibleJointModel&, const ControllerParams& p) { return std::make_unique<MotorPiController>(p); };
  EXPECT_THROW(register_controller(c), ConfigError);
  c.name = "Z";
  c.code = kPiCode;
  EXPECT_THROW(register_controller(c), ConfigError);
  EXPECT_EQ(registered_controller_names(), "'A', 'B', 'C' or 'PI'");
}

TEST(ControllerRegistry, GainsFileConfigAndLcmTakeARegisteredController) {
  register_pi();
  coman::test::Rig r;
  // The gains file: written and read back with the PI block; a gain it does not use refused.
  const std::string path = coman::test::scratch_path("gains_pi.yaml");
  save_gains(gains_with_pi(r.gains), path, "test");
  const GainSet back = load_gains(path);
  ASSERT_NE(back.find("PI"), nullptr);
  EXPECT_EQ(back.get(Phase::RSS, "PI").K_m1, r.gains.get(Phase::RSS, ControllerType::A).K_m1);
  PhaseGains bad = back.get(Phase::DS, "PI");
  bad.K_j2.setConstant(1.0);
  EXPECT_EQ(check_phase_gains(*find_controller("PI"), bad), "K_j2 must be 0 for controllers C and PI");
  // The configuration.
  DaemonConfig cfg = r.cfg;
  cfg.controller = "PI";
  EXPECT_NO_THROW(validate(cfg));
  cfg.controller = "Q";
  try {
    validate(cfg);
    ADD_FAILURE() << "controller Q accepted";
  } catch (const std::exception& e) {
    EXPECT_NE(std::string(e.what()).find("'A', 'B', 'C' or 'PI', got 'Q'"), std::string::npos) << e.what();
  }
  // LCM: the operator's controller switch and a gains update carry its code; others refused.
  const auto& lss = coman::test::stock_models()->lss.rigid;
  const SetpointLimits limits{lss.lower, lss.upper};
  operator_command_t m{};
  m.command = operator_command_t::CMD_SET_CONTROLLER;
  m.controller = kPiCode;
  InboundMsg in;
  auto b = coman::fuzz::encode(m);
  EXPECT_TRUE(decode_operator(b.data(), b.size(), limits, in).ok());
  m.controller = kPiCode + 1;
  b = coman::fuzz::encode(m);
  const Verdict v = decode_operator(b.data(), b.size(), limits, in);
  EXPECT_EQ(v.reason, Reject::kBadCode);
  EXPECT_NE(v.why.find("0 (A), 1 (B), 2 (C) or 9 (PI)"), std::string::npos) << v.why;
  gains_update_t g{};
  g.controller = kPiCode;
  for (int i = 0; i < 6; ++i) {
    g.K_m1[i] = 10.0;
    g.K_m2[i] = 0.5;
  }
  b = coman::fuzz::encode(g);
  EXPECT_TRUE(decode_gains(b.data(), b.size(), in).ok());
}

TEST(ControllerRegistry, TheLoopRunsARegisteredControllerAndSwitchesToItBumplessly) {
  register_pi();
  coman::test::Rig r;
  r.gains = gains_with_pi(r.gains);
  r.loop = std::make_unique<ControlLoop>(r.cfg, r.models, r.gains, *r.hal, *r.q);   // controller A
  Vec6 sp;   // knees bent: the drives hold against gravity, so a switch could bump
  sp << 0.1, 0.3, -0.2, -0.2, 0.3, 0.1;
  r.loop->set_balance_setpoint(sp);
  r.loop->set_mode_local(Mode::Balance, 0);
  r.run(2.0);
  const Vec6 before = r.loop->last_volts();
  ASSERT_GT(before.cwiseAbs().maxCoeff(), 0.5);
  const int activations = MotorPiController::activations;
  InboundMsg m = r.op(kCmdSetController);
  m.controller = kPiCode;
  m.tracking = false;
  r.send(m);
  r.run(0.001);
  EXPECT_EQ(MotorPiController::activations, activations + 1);
  // activate got the command A was giving (on this tick's frame: within a tick's change).
  EXPECT_LT((MotorPiController::last_activation - before).cwiseAbs().maxCoeff(), 0.01);
  EXPECT_EQ(r.loop->controller().name, "PI");
  // The switch's jump is not split into the paper law's parts for a law that has none (its
  // output carries no motor reference; the split once multiplied S by an empty q_link).
  EXPECT_FALSE(r.loop->last_switch_terms().decomposed);
  EXPECT_TRUE(r.loop->last_switch_terms().total.allFinite());
  EXPECT_EQ(r.loop->last_switch_terms().feedforward, Vec6::Zero());
  // Bumpless: the command continues from the last one (the integral took it over), well
  // inside the slew limit that would otherwise have been what bounded the step.
  EXPECT_LT((r.loop->last_volts() - before).cwiseAbs().maxCoeff(), 0.05);
  r.run(0.05);   // the status goes out every 20 ticks
  EXPECT_EQ(r.last_status.controller, kPiCode);
  // It holds the set-point, and its ticks allocate nothing.
  {
    coman::test::AllocCounter count;
    r.run_as_the_runner(1000);
    EXPECT_EQ(count.stop(), 0);
  }
  r.run(2.0);
  EXPECT_EQ(r.loop->mode(), Mode::Balance);
  EXPECT_EQ(r.loop->faults(), 0);
  EXPECT_LT((r.loop->last_frame().q - sp).cwiseAbs().maxCoeff(), 0.02);
  // And back to a paper controller (B): bumpless as well.
  const Vec6 pi_volts = r.loop->last_volts();
  m.controller = 1;
  r.send(m);
  r.run(0.001);
  EXPECT_EQ(r.loop->controller().name, "B");
  EXPECT_FALSE(r.loop->last_switch_terms().decomposed);   // from PI: still not the paper's law
  EXPECT_LT((r.loop->last_volts() - pi_volts).cwiseAbs().maxCoeff(), 0.05);
}
