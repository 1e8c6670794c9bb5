// The daemon configuration's closed choices are enums parsed where the text arrives; a text
// naming none of them is reported by validate() as a ConfigError naming the file and key.
#include <gtest/gtest.h>

#include "coman/core/errors.hpp"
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
