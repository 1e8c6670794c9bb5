// The joint controllers by name: a name -> factory registry (docs/controllers.md, "Adding a
// controller").  The gains file, the daemon's configuration and command line, its LCM
// messages (by code) and the Python bindings all find controllers here, so a new one is
// added by one register_controller call.  Registration and lookups by name happen off the
// real-time thread; the daemon builds its controllers at start-up.
#pragma once

#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "coman/core/controller.hpp"
#include "coman/core/flexible_joint.hpp"

namespace coman {

// Which of the four gain vectors a controller reads (a gains file may give no others).
enum GainUse : unsigned {
  kUsesKm1 = 1u << 0,
  kUsesKm2 = 1u << 1,
  kUsesKj1 = 1u << 2,
  kUsesKj2 = 1u << 3,
};

using ControllerFactory =
    std::function<std::unique_ptr<JointController>(const FlexibleJointModel&, const ControllerParams&)>;

struct ControllerInfo {
  std::string name;          // as written in gains files, the config and on the command line
  std::int8_t code = -1;     // on the wire (operator_command_t / gains_update_t .controller), 0..127
  std::string description;
  unsigned uses = kUsesKm1 | kUsesKm2;   // GainUse bits
  ControllerFactory make;
  // Extra parameter rules beyond the common ones (finite; K_m1, K_m2 > 0 where used; 0
  // where unused): "" when they hold, else what is wrong.  May be empty.
  std::function<std::string(const PhaseGains&)> check;
};

// Adds a controller; throws ConfigError for an empty or taken name, a code outside 0..127 or
// taken, or no factory.  The paper's A, B and C (codes 0, 1, 2) are always registered.
void register_controller(ControllerInfo info);
// Every registered controller, in registration order (A, B, C first).
std::vector<const ControllerInfo*> registered_controllers();
// nullptr when not registered.
const ControllerInfo* find_controller(const std::string& name);
const ControllerInfo* find_controller(int code);
// The registered controller or ConfigError "<what>: expected 'A', 'B' or 'C', got 'X'".
const ControllerInfo& controller_or_throw(const std::string& name, const std::string& what);
// "'A', 'B' or 'C'": the registered names, for error messages.
std::string registered_controller_names();
// The rules for a block of gains of controller c: "" when they hold, else what is wrong.
std::string check_phase_gains(const ControllerInfo& c, const PhaseGains& g);
// g with the gains c does not use set to zero (what a dict of all four becomes).
PhaseGains used_gains(const ControllerInfo& c, const PhaseGains& g);
// Validates the parameters, then builds the controller (ConfigError naming the controller).
std::unique_ptr<JointController> make_controller(const ControllerInfo& c, const FlexibleJointModel& model,
                                                 const ControllerParams& params);

}  // namespace coman
