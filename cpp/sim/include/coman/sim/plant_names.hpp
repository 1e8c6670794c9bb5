// The plants by name, header-only: what the daemon's configuration checks (--plant,
// sim.plant, the `auto` choices) without linking a simulator (a robot build links none).
// The factories are in plant_registry.cpp, in this order; a plant is added in these two
// files (plant_registry.cpp static_asserts that they agree).
#pragma once

#include <iterator>
#include <string>

namespace coman::sim {

struct PlantInfo {
  const char* name;          // "reduced", "contact", "mujoco"
  const char* description;   // one line, for --help and error messages
  // The feet are free bodies on a ground: the CoP moves, feet roll and lift, the robot can
  // fall.  The daemon's `auto` choices (FT-driven switching, CoP feedback) treat such a
  // plant like the robot; the reduced plant's feet are bolted down.
  bool free_feet;
};

inline constexpr PlantInfo kPlants[] = {
    {"reduced", "the paper's switched DS/LSS/RSS flexible-joint models, support foot bolted down", false},
    {"contact", "planar floating base on compliant heel/toe contacts with Coulomb friction", true},
    {"mujoco", "the same SEA drives on MuJoCo's rigid bodies and soft contacts (generated MJCF)", true},
};
inline constexpr int kNumPlants = static_cast<int>(std::size(kPlants));

// nullptr when no plant has that name.
inline const PlantInfo* find_plant(const std::string& name) {
  for (const PlantInfo& p : kPlants)
    if (name == p.name) return &p;
  return nullptr;
}

// The names, joined by sep ("reduced, contact, mujoco").
inline std::string plant_names(const char* sep = ", ") {
  std::string s;
  for (const PlantInfo& p : kPlants) {
    if (!s.empty()) s += sep;
    s += p.name;
  }
  return s;
}

}  // namespace coman::sim
