#include "trajectory_file.hpp"

#include <cmath>
#include <fstream>
#include <limits>
#include <sstream>
#include <stdexcept>

#include "coman/core/input_file.hpp"
#include "coman/core/sensor_frame.hpp"

namespace coman::daemon {

namespace {
const char* kCols[] = {"t", "phase"};
}  // namespace

Trajectory Trajectory::load(const std::string& path) {
  const double inf = std::numeric_limits<double>::infinity();
  return load(path, Vec6::Constant(-inf), Vec6::Constant(inf));
}

Trajectory Trajectory::load(const std::string& path, const Vec6& lower, const Vec6& upper) {
  if (const std::string why = unreadable_file_reason(path); !why.empty())
    throw std::runtime_error(path + ": cannot open trajectory file (" + why + ")");
  std::ifstream in(path);
  if (!in) throw std::runtime_error(path + ": cannot open trajectory file");
  Trajectory tr;
  tr.source_ = path;
  std::string line;
  int lineno = 0;
  std::vector<std::string> header;
  auto fail = [&](const std::string& what) {
    throw std::runtime_error(path + ":" + std::to_string(lineno) + ": " + what);
  };
  // Header.
  while (std::getline(in, line)) {
    ++lineno;
    if (line.empty() || line[0] == '#') continue;
    std::stringstream ss(line);
    for (std::string c; std::getline(ss, c, ',');) header.push_back(c);
    break;
  }
  std::vector<std::string> want = {kCols[0], kCols[1]};
  for (const char* pre : {"q_", "qd_", "qdd_", "q3_", "q4_"})
    for (const char* d : kDriveNames) want.push_back(std::string(pre) + d);
  for (const char* c : {"com_x", "com_z", "zmp_x", "left_sole_x", "right_sole_x"}) want.push_back(c);
  if (header.size() < want.size()) fail("header: expected at least the columns t,phase,q_LA..q4_RA,com_x,com_z,zmp_x,left_sole_x,right_sole_x");
  for (std::size_t i = 0; i < want.size(); ++i)
    if (header[i] != want[i]) fail("header column " + std::to_string(i + 1) + ": expected '" + want[i] + "', got '" + header[i] + "'");
  // Rows.
  while (std::getline(in, line)) {
    ++lineno;
    if (line.empty() || line[0] == '#') continue;
    std::stringstream ss(line);
    std::vector<std::string> f;
    for (std::string c; std::getline(ss, c, ',');) f.push_back(c);
    if (f.size() != header.size()) fail("expected " + std::to_string(header.size()) + " columns, got " + std::to_string(f.size()));
    TrajectorySample s;
    auto num = [&](std::size_t i) {
      char* end = nullptr;
      const double x = std::strtod(f[i].c_str(), &end);
      if (f[i].empty() || *end != '\0' || !std::isfinite(x))
        fail("column '" + header[i] + "': expected a finite number, got '" + f[i] + "'");
      return x;
    };
    s.t = num(0);
    if (!parse_phase(f[1], s.phase)) fail("column 'phase': expected DS, LSS or RSS, got '" + f[1] + "'");
    Vec6* parts[] = {&s.ref.q, &s.ref.qd, &s.ref.qdd, &s.ref.q3, &s.ref.q4};
    for (int p = 0; p < 5; ++p)
      for (int j = 0; j < 6; ++j) (*parts[p])[j] = num(2 + 6 * p + j);
    for (int j = 0; j < 6; ++j)
      if (!(s.ref.q[j] >= lower[j] && s.ref.q[j] <= upper[j]))
        fail("column '" + header[static_cast<std::size_t>(2 + j)] + "': " + std::to_string(s.ref.q[j]) +
             " rad outside the joint limits [" + std::to_string(lower[j]) + ", " + std::to_string(upper[j]) + "]");
    s.com_x = num(32);
    s.zmp_x = num(34);
    s.left_sole_x = num(35);
    s.right_sole_x = num(36);
    if (!tr.samples_.empty()) {
      const double dt = s.t - tr.samples_.back().t;
      if (!(dt > 0)) fail("time must increase");
      if (tr.samples_.size() == 1) tr.dt_ = dt;
      else if (std::abs(dt - tr.dt_) > 1e-6 * tr.dt_ + 1e-9) fail("rows must be evenly spaced in time");
      if (s.phase != tr.samples_.back().phase) tr.switches_.push_back({s.t, tr.samples_.back().phase, s.phase});
    } else if (std::abs(s.t) > 1e-12) {
      fail("the first row must be at t = 0");
    }
    tr.samples_.push_back(s);
  }
  if (tr.samples_.size() < 2) throw std::runtime_error(path + ": a trajectory needs at least two rows");
  return tr;
}

const TrajectorySample& Trajectory::at(double t) const {
  if (t <= 0.0) return samples_.front();
  const std::size_t k = static_cast<std::size_t>(std::floor(t / dt_ + 1e-9));
  return samples_[std::min(k, samples_.size() - 1)];
}

}  // namespace coman::daemon
