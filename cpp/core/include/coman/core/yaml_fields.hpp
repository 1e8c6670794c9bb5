// Reading validated fields from a YAML configuration file (yaml-cpp), shared by the robot
// configuration (coman_config.cpp) and the daemon's (daemon_config.cpp): every failure is a
// ConfigError "<file>: <key>: <what was expected>", and nothing falls back to a default.
// Header-only; its users link yaml-cpp themselves.
#pragma once

#include <cmath>
#include <filesystem>
#include <initializer_list>
#include <string>
#include <yaml-cpp/yaml.h>

#include "coman/core/errors.hpp"
#include "coman/core/input_file.hpp"

namespace coman::yaml_fields {

// The YAML document of file path, described as `what` ("gains file") in errors: a
// ConfigError "<path>: cannot open <what> (is a folder, expected a file)", "<path>:
// malformed YAML: ..." or "<path>: cannot read <what>: ...".
inline YAML::Node load_yaml_file(const std::string& path, const std::string& what) {
  if (const std::string why = unreadable_file_reason(path); !why.empty())
    throw ConfigError(path + ": cannot open " + what + " (" + why + ")");
  try {
    return YAML::LoadFile(path);
  } catch (const YAML::BadFile&) {
    throw ConfigError(path + ": cannot open " + what);
  } catch (const YAML::Exception& e) {
    throw ConfigError(path + ": malformed YAML: " + e.what());
  } catch (const std::ios_base::failure& e) {   // a read error after a successful open
    throw ConfigError(path + ": cannot read " + what + ": " + e.what());
  }
}

struct Ctx {
  std::string file;
  [[noreturn]] void fail(const std::string& key, const std::string& what) const {
    throw ConfigError(file + ": " + key + ": " + what);
  }
};

// n[key], which must exist; n must be a mapping.  parent names n in messages ("" = top).
inline YAML::Node child(const Ctx& c, const YAML::Node& n, const std::string& parent,
                        const std::string& key) {
  const std::string full = parent.empty() ? key : parent + "." + key;
  if (!n || !n.IsMap()) c.fail(parent.empty() ? "<top level>" : parent, "expected a mapping");
  YAML::Node v = n[key];
  if (!v) c.fail(full, "missing (required)");
  return v;
}

inline double number(const Ctx& c, const YAML::Node& v, const std::string& key, bool positive = false) {
  double x = 0.0;
  try {
    x = v.as<double>();
  } catch (const YAML::Exception&) {
    c.fail(key, "expected a number");
  }
  if (!std::isfinite(x)) c.fail(key, "expected a finite number");
  if (positive && !(x > 0.0)) c.fail(key, "expected a number > 0, got " + std::to_string(x));
  return x;
}

inline std::string text(const Ctx& c, const YAML::Node& v, const std::string& key,
                        bool allow_empty = false) {
  if (!v.IsScalar()) c.fail(key, "expected a string");
  const std::string s = v.as<std::string>();
  if (s.empty() && !allow_empty) c.fail(key, "expected a non-empty string");
  return s;
}

inline bool boolean(const Ctx& c, const YAML::Node& v, const std::string& key) {
  try {
    return v.as<bool>();
  } catch (const YAML::Exception&) {
    c.fail(key, "expected true or false");
  }
}

// Every key of mapping n is one of keys.
inline void check_known(const Ctx& c, const YAML::Node& n, const std::string& parent,
                        std::initializer_list<const char*> keys) {
  for (const auto& kv : n) {
    const std::string k = kv.first.as<std::string>();
    bool ok = false;
    for (const char* x : keys) ok = ok || k == x;
    if (!ok) c.fail(parent.empty() ? k : parent + "." + k, "unknown key");
  }
}

// A path in file base_file, relative to that file's folder unless absolute.
inline std::string resolve_path(const std::string& base_file, const std::string& p) {
  if (p.empty() || std::filesystem::path(p).is_absolute()) return p;
  return (std::filesystem::path(base_file).parent_path() / p).lexically_normal().string();
}

}  // namespace coman::yaml_fields
