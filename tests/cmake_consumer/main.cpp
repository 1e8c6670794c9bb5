// robot_mass CONFIG: the robot's total mass from a coman.yaml, through coman::core.
#include <cstdio>
#include <exception>

#include "coman/core/coman_models.hpp"

int main(int argc, char** argv) {
  if (argc != 2) {
    std::fprintf(stderr, "usage: robot_mass CONFIG\n");
    return 2;
  }
  try {
    const auto models = coman::load_coman_models(argv[1]);
    std::printf("%.17g\n", models->robot.total_mass());
  } catch (const std::exception& e) {
    std::fprintf(stderr, "robot_mass: %s\n", e.what());
    return 1;
  }
  return 0;
}
