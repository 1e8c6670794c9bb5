// The simulated robot's imperfections from the daemon's configuration or command line
// (docs/sim.md "Imperfections"): a preset name (none, paper-like) or a YAML file holding an
// `imperfections:` block (an optional `preset` to start from, an optional `seed`, then any
// field of coman::sim::Imperfections by name).
#pragma once

#include <cstdint>
#include <string>

#include "coman/sim/imperfections.hpp"

namespace coman::daemon {

// spec: "none", "paper-like" or a YAML file; seed >= 0 overrides the file's (and the
// preset's default 1).  std::runtime_error naming the file and field otherwise.
sim::Imperfections load_imperfections(const std::string& spec, long long seed);

}  // namespace coman::daemon
