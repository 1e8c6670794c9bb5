// Exceptions thrown while loading or building models.  Messages always name the file and
// the field (URDF link/joint, YAML key) and say what was expected.
#pragma once

#include <stdexcept>
#include <string>

namespace coman {

// A robot description (URDF) or model specification that cannot be used.
class ModelError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// A YAML configuration file that is missing, malformed or has an invalid value.
class ConfigError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

}  // namespace coman
