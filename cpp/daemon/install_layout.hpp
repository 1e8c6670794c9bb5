#pragma once
// Where an installed coman_daemon finds its default configuration: relative to its own
// executable, in the Python package's layout (coman/bin/coman_daemon beside
// coman/data/config/daemon.yaml, whose robot_config and gains are relative to it).  No
// source path is compiled in, so a copied or relocated installation keeps working.
#include <filesystem>
#include <string>
#include <system_error>

namespace coman::daemon {

inline std::string default_daemon_config_path() {
  std::error_code ec;
  const std::filesystem::path exe = std::filesystem::read_symlink("/proc/self/exe", ec);
  const std::filesystem::path rel = std::filesystem::path("data") / "config" / "daemon.yaml";
  return ec ? rel.string() : (exe.parent_path().parent_path() / rel).string();
}

}  // namespace coman::daemon
