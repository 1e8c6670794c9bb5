// Whether a path can be read as an input file, asked before opening it: std::ifstream
// opens a folder without complaint on Linux and fails only on the first read, with
// "basic_filebuf::underflow error reading the file: Is a directory", which names neither
// the file nor the mistake.  Every loader of a file the user names (configurations, gains,
// URDF, trajectory) asks this first and puts the answer in its own error.
#pragma once

#include <filesystem>
#include <fstream>
#include <string>

namespace coman {

// "" when path is a regular file that opens for reading; otherwise why not, in words
// that fit after "<path>: cannot open <what> (...)".
inline std::string unreadable_file_reason(const std::string& path) {
  namespace fs = std::filesystem;
  std::error_code ec;
  const fs::file_status st = fs::status(path, ec);
  if (ec || !fs::exists(st)) return "no such file";
  if (fs::is_directory(st)) return "is a folder, expected a file";
  if (!fs::is_regular_file(st)) return "not a regular file";
  if (!std::ifstream(path)) return "not readable";
  return "";
}

}  // namespace coman
