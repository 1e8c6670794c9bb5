// The daemon's modes (docs/daemon.md, "Modes"); values match operator_command_t MODE_* and
// controller_status_t constants.
#pragma once

#include <cstdint>

namespace coman::daemon {

enum class Mode : std::int8_t { Idle = 0, Hold = 1, Balance = 2, Walk = 3, Safe = 4, Estop = 5, Damp = 6 };
const char* mode_name(Mode m);

}  // namespace coman::daemon
