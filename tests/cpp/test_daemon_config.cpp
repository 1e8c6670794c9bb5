// The daemon configuration's choices are parsed where the text arrives (enums; the open
// registries' keys resolved to their entries); a text
// naming none of them is reported by validate() as a ConfigError naming the file and key.
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <iterator>

#include "coman/core/errors.hpp"
#include "coman/core/feedforward.hpp"
#include "daemon_config.hpp"
#include "test_support.hpp"

using namespace coman;
using namespace coman::daemon;

namespace {
std::string refusal(const DaemonConfig& d) {
  try {
    validate(d);
  } catch (const ConfigError& e) {
    return e.what();
  }
  return "";
}

// config/daemon.yaml as shipped.
std::string stock_config() {
  std::ifstream in(coman::test::source_path("config/daemon.yaml"));
  return std::string((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
}

// A variant of the stock file with its relative robot_config / gains paths made absolute,
// written to a scratch file; returns its path.
std::string write_stock_variant(std::string text, const std::string& name) {
  for (const std::string k : {"robot_config: ", "gains: "})
    text.replace(text.find("\n" + k) + 1, k.size(), k + coman::test::source_path("config") + "/");
  const std::string path = coman::test::scratch_path(name);
  std::ofstream(path) << text;
  return path;
}

// The stock file with the line starting `line` (e.g. "  gain_blend: 0.0 ") replaced by `with`,
// written as `name`: its path.
std::string stock_with(const std::string& line, const std::string& with, const std::string& name) {
  std::string text = stock_config();
  const auto at = text.find(line);
  EXPECT_NE(at, std::string::npos) << line;
  if (at != std::string::npos) text.replace(at, line.size(), with);
  return write_stock_variant(text, name);
}

// Loading `path` is refused with a message that starts its reason with `path: what`.
void expect_refused(const std::string& path, const std::string& what) {
  try {
    load_daemon_config(path);
    ADD_FAILURE() << path << " was accepted (expected: " << what << ")";
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find(path + ": " + what), std::string::npos) << e.what();
  }
}
}  // namespace

TEST(DaemonConfig, ChoicesAreEnumsAndABadOneNamesItsKey) {
  DaemonConfig d = load_daemon_config(coman::test::source_path("config/daemon.yaml"));
  EXPECT_EQ(d.initial_mode, Mode::Hold);
  EXPECT_EQ(d.switch_on, SwitchOn::Auto);
  d.switch_on = "forces";   // as --switch-on forces
  d.initial_phase = "RSS";
  EXPECT_EQ(d.switch_on, SwitchOn::Forces);
  EXPECT_EQ(d.initial_phase, Phase::RSS);
  EXPECT_TRUE(switch_on_forces(d));
  EXPECT_EQ(refusal(d), "");
  d.cop_feedback = "maybe";
  EXPECT_EQ(refusal(d), d.source + ": cop_feedback.enabled: expected one of auto, on, off, got 'maybe'");
  d.cop_feedback = CopFeedback::Off;
  d.initial_mode = "jog";
  EXPECT_NE(refusal(d).find("initial_mode (--mode): expected one of idle, hold, balance, walk, got 'jog'"), std::string::npos);
  d.initial_mode = "walk";
  d.rate_hz = 1e6;   // the remaining checks are ConfigErrors too
  EXPECT_NE(refusal(d).find(": rate_hz: expected a value in"), std::string::npos);
}

// hal and realtime.pacing are enums too; sim.plant and controller are keys of their open
// registries, resolved to the registry's entry where the text arrives (registry_key.hpp).
TEST(DaemonConfig, HalPlantPacingAndControllerAreResolvedOnceAndABadOneNamesItsKey) {
  DaemonConfig d = load_daemon_config(coman::test::source_path("config/daemon.yaml"));
  EXPECT_EQ(d.hal, HalKind::Sim);
  EXPECT_EQ(d.pacing, RobotPacing::Frames);
  ASSERT_NE(d.plant.info(), nullptr);
  EXPECT_STREQ(d.plant.info()->name, "reduced");
  EXPECT_FALSE(d.plant.info()->free_feet);
  ASSERT_NE(d.controller.info(), nullptr);
  EXPECT_EQ(d.controller.info()->name, "A");
  EXPECT_EQ(d.feedforward.terms(), kFfExact);
  d.hal = "robot";   // as --hal robot
  d.pacing = "clock";
  d.plant = "contact";
  d.controller = "C";
  d.feedforward = "gravity+rates";
  EXPECT_EQ(d.hal, HalKind::Robot);
  EXPECT_EQ(d.pacing, RobotPacing::Clock);
  EXPECT_TRUE(d.plant.info()->free_feet);
  EXPECT_EQ(d.controller.info()->code, 2);
  EXPECT_EQ(feedforward_terms(d), kFfGravity | kFfRates);
  EXPECT_TRUE(paced(d));
  EXPECT_EQ(refusal(d), "");
  const std::string& s = d.source;
  d.hal = "hardware";
  EXPECT_EQ(refusal(d), s + ": hal: expected one of sim, robot, idle, got 'hardware'");
  d.hal = HalKind::Idle;
  EXPECT_FALSE(paced(d));
  d.pacing = "";
  EXPECT_EQ(refusal(d), s + ": realtime.pacing: expected one of frames, clock, got '(empty)'");
  d.pacing = RobotPacing::Frames;
  d.plant = "mujoko";
  EXPECT_EQ(refusal(d), s + ": sim.plant (--plant): expected one of reduced, contact, mujoco, got 'mujoko'");
  EXPECT_EQ(d.plant.info(), nullptr);
  d.plant = "mujoco";
  d.controller = "Z";
  const std::string bad_controller = refusal(d);
  EXPECT_EQ(bad_controller.rfind(s + ": controller (--controller): expected one of the registered controllers 'A', 'B'", 0), 0u)
      << bad_controller;
  EXPECT_NE(bad_controller.find("got 'Z'"), std::string::npos) << bad_controller;
  d.controller = "B";
  d.feedforward = "gravity+magic";
  EXPECT_NE(refusal(d).find(s + ": feedforward (--feedforward): expected exact, gravity, none"), std::string::npos);
  d.feedforward = "none";
  EXPECT_EQ(feedforward_terms(d), kFfNone);
  EXPECT_EQ(refusal(d), "");
}

// The last two checks that were std::runtime_error are ConfigErrors naming their key.
TEST(DaemonConfig, LockstepAndCalibrationRefusalsAreConfigErrorsNamingTheKey) {
  DaemonConfig d = load_daemon_config(coman::test::source_path("config/daemon.yaml"));
  d.lockstep = true;   // hal: sim
  EXPECT_EQ(refusal(d), d.source + ": robot_hal.lockstep (--lockstep): needs hal: robot (--hal robot), got hal 'sim'");
  d.hal = HalKind::Robot;
  EXPECT_EQ(refusal(d), "");
  d.calibration.motor_offset[3] = 2.0;   // more than a quarter turn
  EXPECT_NE(refusal(d).find(d.source + ": robot_hal.calibration.motor_offset[3] (RH): "), std::string::npos);
  d.calibration.motor_offset[3] = 0.0;
  d.calibration.ft_bias_left[0] = 1e9;
  EXPECT_NE(refusal(d).find(d.source + ": robot_hal.calibration.ft_bias_left[0]: "), std::string::npos);
}

// realtime.wakeup_spin_us (rt_runner.cpp's hybrid wait): 90 us by default; negative, above
// 1000 us, or half the period or more at the run's rate, it is refused naming the key, and
// so is a value that is not a number in the file.
TEST(DaemonConfig, WakeupSpinIsBoundedByThePeriodAndABadOneNamesItsKey) {
  DaemonConfig d = load_daemon_config(coman::test::source_path("config/daemon.yaml"));
  EXPECT_EQ(d.wakeup_spin_us, 90);
  EXPECT_EQ(refusal(d), "");
  d.wakeup_spin_us = -1;
  EXPECT_NE(refusal(d).find(": realtime.wakeup_spin_us: expected a value in [0"), std::string::npos) << refusal(d);
  d.wakeup_spin_us = 1001;
  EXPECT_NE(refusal(d).find(": realtime.wakeup_spin_us: expected a value in [0"), std::string::npos) << refusal(d);
  d.rate_hz = 5000;   // as --rate 5000: a 200 us period
  d.wakeup_spin_us = 100;
  EXPECT_EQ(refusal(d), d.source + ": realtime.wakeup_spin_us: 100 us must be under half the period (200 us at rate_hz 5000)");
  d.wakeup_spin_us = 99;
  EXPECT_EQ(refusal(d), "");
  // In the file: the key is read, and a text is refused naming it.
  const std::string stock = stock_config();
  const std::string key = "wakeup_spin_us: 90 ";
  ASSERT_NE(stock.find(key), std::string::npos);
  auto with_spin = [&](const std::string& value, const std::string& name) {
    std::string text = stock;
    text.replace(text.find(key), key.size(), "wakeup_spin_us: " + value + " ");
    for (const std::string k : {"robot_config: ", "gains: "})   // the stock relative paths, made absolute
      text.replace(text.find("\n" + k) + 1, k.size(), k + coman::test::source_path("config") + "/");
    const std::string path = coman::test::scratch_path(name);
    std::ofstream(path) << text;
    return path;
  };
  EXPECT_EQ(load_daemon_config(with_spin("40", "spin_good.yaml")).wakeup_spin_us, 40);
  const std::string bad = with_spin("soon", "spin_bad.yaml");
  try {
    load_daemon_config(bad);
    ADD_FAILURE() << "a text for realtime.wakeup_spin_us was accepted";
  } catch (const std::exception& e) {
    EXPECT_NE(std::string(e.what()).find("realtime.wakeup_spin_us"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find(bad), std::string::npos) << e.what();
  }
}

// walk.ds_law and walk.ds_feedforward (issue 13): optional keys (a file without them is the
// paper's law, per-leg with the CoP layer as before), enums whose bad text is refused naming
// the key, and ds_law decides the per-leg DS law independently of the CoP layer.
TEST(DaemonConfig, DsLawAndDsFeedforwardAreOptionalChoicesIndependentOfTheCopLayer) {
  DaemonConfig d = load_daemon_config(coman::test::source_path("config/daemon.yaml"));
  EXPECT_EQ(d.ds_law, DsLaw::Auto);
  EXPECT_EQ(d.ds_feedforward, DsFeedforward::Paper);
  d.cop_feedback = CopFeedback::Off;
  EXPECT_FALSE(ds_per_leg(d));            // auto, no layer: the paper's lumped law
  d.cop_feedback = CopFeedback::On;
  EXPECT_TRUE(ds_per_leg(d));             // auto with the layer: cop_feedback.ds_legs
  d.cop_ds_legs = false;
  EXPECT_FALSE(ds_per_leg(d));
  d.ds_law = "per_leg";                   // as --ds-law per_leg
  d.cop_feedback = CopFeedback::Off;
  EXPECT_TRUE(ds_per_leg(d));             // the per-leg law without the CoP layer
  d.ds_law = "paper";
  d.cop_feedback = CopFeedback::On;
  d.cop_ds_legs = true;
  EXPECT_FALSE(ds_per_leg(d));            // the paper's law with the layer on
  EXPECT_EQ(refusal(d), "");
  d.ds_law = "both";
  EXPECT_EQ(refusal(d), d.source + ": walk.ds_law (--ds-law): expected one of auto, paper, per_leg, got 'both'");
  d.ds_law = DsLaw::PerLeg;
  d.ds_feedforward = "blend";
  EXPECT_EQ(refusal(d), d.source + ": walk.ds_feedforward (--ds-feedforward): expected one of paper, whole_body, got 'blend'");
  // In a file: the keys are optional, read when there, and a bad one names file and key.
  const std::string stock = stock_config();
  const std::string law = "  ds_law: auto ", ff = "  ds_feedforward: paper ";
  ASSERT_NE(stock.find(law), std::string::npos);
  ASSERT_NE(stock.find(ff), std::string::npos);
  const auto write = write_stock_variant;
  std::string without = stock;
  without.replace(without.find(law), law.size(), "  # ");
  without.replace(without.find(ff), ff.size(), "  # ");
  const DaemonConfig w = load_daemon_config(write(without, "ds_law_absent.yaml"));
  EXPECT_EQ(w.ds_law, DsLaw::Auto);
  EXPECT_EQ(w.ds_feedforward, DsFeedforward::Paper);
  std::string set = stock;
  set.replace(set.find(law), law.size(), "  ds_law: per_leg ");
  set.replace(set.find(ff), ff.size(), "  ds_feedforward: whole_body ");
  const DaemonConfig s = load_daemon_config(write(set, "ds_law_set.yaml"));
  EXPECT_EQ(s.ds_law, DsLaw::PerLeg);
  EXPECT_EQ(s.ds_feedforward, DsFeedforward::WholeBody);
  std::string bad = stock;
  bad.replace(bad.find(ff), ff.size(), "  ds_feedforward: smooth ");
  const std::string path = write(bad, "ds_ff_bad.yaml");
  try {
    load_daemon_config(path);
    ADD_FAILURE() << "walk.ds_feedforward: smooth was accepted";
  } catch (const ConfigError& e) {
    EXPECT_EQ(std::string(e.what()), path + ": walk.ds_feedforward (--ds-feedforward): expected one of paper, whole_body, got 'smooth'");
  }
}

// The recovery step's keys (cop_feedback.recovery_step ...): on in the stock file, the landed
// stance without the layer, a bad value refused naming its key.
TEST(DaemonConfig, RecoveryStepKeysAreReadAndABadOneNamesItsKey) {
  DaemonConfig d = load_daemon_config(coman::test::source_path("config/daemon.yaml"));
  EXPECT_TRUE(d.recovery_step.enabled);
  EXPECT_FALSE(d.recovery_step.stance_layer);
  EXPECT_NE(to_yaml(d).find("step_stance_layer: false"), std::string::npos);
  const std::string layer = "  step_stance_layer: false ";
  ASSERT_NE(stock_config().find(layer), std::string::npos);
  EXPECT_TRUE(load_daemon_config(stock_with(layer, "  step_stance_layer: true ", "stance_layer_on.yaml"))
                  .recovery_step.stance_layer);
  expect_refused(stock_with(layer, "  step_stance_layer: 2 ", "stance_layer_bad.yaml"),
                 "cop_feedback.step_stance_layer: expected true or false");
  EXPECT_GT(d.recovery_step.time, 0.0);
  EXPECT_EQ(refusal(d), "");
  d.recovery_step.time = 0.0;
  EXPECT_NE(refusal(d).find(": cop_feedback.step_time: expected a value in"), std::string::npos);
  d.recovery_step.time = 0.3;
  d.recovery_step.min_length = 0.15;
  d.recovery_step.max_length = 0.1;
  EXPECT_EQ(refusal(d), d.source + ": cop_feedback.step_max_length: must not be below cop_feedback.step_min_length");
  d.recovery_step.max_length = 0.2;
  EXPECT_GT(d.recovery_step.pin_time, 0.0);
  d.recovery_step.pin_time = -0.1;
  EXPECT_NE(refusal(d).find(": cop_feedback.step_pin_time: expected a value in"), std::string::npos);
  d.recovery_step.pin_time = 0.1;
  EXPECT_GT(d.recovery_step.max_rate, 0.0);
  EXPECT_NE(to_yaml(d).find("step_max_rate: "), std::string::npos);
  d.recovery_step.max_rate = -1.0;
  EXPECT_NE(refusal(d).find(": cop_feedback.step_max_rate: expected a value in"), std::string::npos);
  d.recovery_step.max_rate = 5.0;
  EXPECT_GT(d.recovery_step.knee_lift, 0.0);
  EXPECT_NE(to_yaml(d).find("step_knee_lift: "), std::string::npos);
  d.recovery_step.knee_lift = 1.5;
  EXPECT_NE(refusal(d).find(": cop_feedback.step_knee_lift: expected a value in"), std::string::npos);
}

// The load split's keys (cop_feedback.load_split_*, load_split.hpp): read from the file,
// printed by --print-config, a bad value refused naming the key.
TEST(DaemonConfig, LoadSplitKeysAreReadAndABadOneNamesItsKey) {
  DaemonConfig d = load_daemon_config(coman::test::source_path("config/daemon.yaml"));
  EXPECT_GT(d.cop_load_split.gain, 0.0);
  EXPECT_GT(d.cop_load_split.max_offset, 0.0);
  EXPECT_EQ(refusal(d), "");
  EXPECT_NE(to_yaml(d).find("load_split_gain: "), std::string::npos);
  d.cop_load_split.gain = -1e-3;
  EXPECT_NE(refusal(d).find(": cop_feedback.load_split_gain: expected a value in"), std::string::npos);
  d.cop_load_split.gain = 1e-3;
  d.cop_load_split.max_offset = 0.5;
  EXPECT_NE(refusal(d).find(": cop_feedback.max_load_split_offset: expected a value in"), std::string::npos);
  d.cop_load_split.max_offset = 0.01;
  d.cop_load_split.leak_time = std::nan("");
  EXPECT_NE(refusal(d).find(": cop_feedback.load_split_leak_time: expected a value in"), std::string::npos);
}

// walk.gain_blend (issue 13, gain_blend.hpp): an optional number of seconds, 0 (off) when
// absent; outside [0, 1] s or not a number it is refused naming file and key.
TEST(DaemonConfig, BumplessTimeConstantIsAutoOrSecondsFromATickToTheShortestPhase) {
  DaemonConfig d = load_daemon_config(coman::test::source_path("config/daemon.yaml"));
  EXPECT_EQ(d.bumpless_time_constant, 0.0);   // auto
  d.plant = "contact";                         // FT switching (switch_on auto = forces)
  EXPECT_TRUE(switch_on_forces(d));
  EXPECT_EQ(bumpless_time_constant(d), 0.015);
  EXPECT_NE(to_yaml(d).find("bumpless_time_constant: auto   # 0.015"), std::string::npos) << to_yaml(d);
  d.cop_feedback = CopFeedback::Off;           // FT switching without the layer's load split
  EXPECT_EQ(bumpless_time_constant(d), 0.05);
  d.cop_feedback = CopFeedback::Auto;
  d.plant = "reduced";                         // the schedule
  EXPECT_FALSE(switch_on_forces(d));
  EXPECT_EQ(bumpless_time_constant(d), 0.05);
  d.bumpless_time_constant = 0.03;
  EXPECT_EQ(bumpless_time_constant(d), 0.03);
  EXPECT_EQ(refusal(d), "");
  for (double bad : {-0.01, 0.0005, 0.5, std::nan("")}) {
    d.bumpless_time_constant = bad;
    EXPECT_EQ(refusal(d).rfind(d.source + ": walk.bumpless_time_constant (auto or seconds): expected a value in [", 0), 0u)
        << bad << ": " << refusal(d);
  }
  const std::string key = "  bumpless_time_constant: auto ";
  EXPECT_EQ(load_daemon_config(stock_with(key, "  # ", "bump_tau_absent.yaml")).bumpless_time_constant, 0.0);
  EXPECT_EQ(load_daemon_config(stock_with(key, "  bumpless_time_constant: 0.02 ", "bump_tau_set.yaml")).bumpless_time_constant,
            0.02);
  // 0 is how auto is kept: a written 0 would read as auto.
  expect_refused(stock_with(key, "  bumpless_time_constant: 0 ", "bump_tau_zero.yaml"),
                 "walk.bumpless_time_constant: expected auto or seconds");
  expect_refused(stock_with(key, "  bumpless_time_constant: fast ", "bump_tau_bad.yaml"), "walk.bumpless_time_constant");
}

TEST(DaemonConfig, GainBlendIsAnOptionalDurationRefusedOutsideZeroToOneSecond) {
  DaemonConfig d = load_daemon_config(coman::test::source_path("config/daemon.yaml"));
  EXPECT_EQ(d.gain_blend, 0.0);
  d.gain_blend = 0.05;
  EXPECT_EQ(refusal(d), "");
  EXPECT_NE(to_yaml(d).find("gain_blend: 0.05"), std::string::npos);
  d.gain_blend = -0.01;
  EXPECT_EQ(refusal(d).rfind(d.source + ": walk.gain_blend (--gain-blend): expected a value in [0", 0), 0u) << refusal(d);
  d.gain_blend = 1.5;
  EXPECT_NE(refusal(d).find("walk.gain_blend (--gain-blend)"), std::string::npos);
  d.gain_blend = std::nan("");
  EXPECT_NE(refusal(d).find("walk.gain_blend (--gain-blend)"), std::string::npos);
  const std::string stock = stock_config();
  const std::string key = "  gain_blend: 0.0 ";
  ASSERT_NE(stock.find(key), std::string::npos);
  const auto write = write_stock_variant;
  std::string without = stock;
  without.replace(without.find(key), key.size(), "  # ");
  EXPECT_EQ(load_daemon_config(write(without, "gain_blend_absent.yaml")).gain_blend, 0.0);
  std::string set = stock;
  set.replace(set.find(key), key.size(), "  gain_blend: 0.08 ");
  EXPECT_EQ(load_daemon_config(write(set, "gain_blend_set.yaml")).gain_blend, 0.08);
  std::string bad = stock;
  bad.replace(bad.find(key), key.size(), "  gain_blend: soon ");
  const std::string path = write(bad, "gain_blend_bad.yaml");
  try {
    load_daemon_config(path);
    ADD_FAILURE() << "walk.gain_blend: soon was accepted";
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find(path + ": walk.gain_blend"), std::string::npos) << e.what();
  }
  std::string negative = stock;
  negative.replace(negative.find(key), key.size(), "  gain_blend: -1 ");
  const std::string npath = write(negative, "gain_blend_negative.yaml");
  try {
    load_daemon_config(npath);
    ADD_FAILURE() << "walk.gain_blend: -1 was accepted";
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find(npath + ": walk.gain_blend (--gain-blend): expected a value in [0"),
              std::string::npos) << e.what();
  }
}
