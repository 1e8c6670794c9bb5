#pragma once
// Wall-clock time of coman_daemon's phases from start-up to exit (--timing): where a short
// simulated trial spends its time (bench/bench_campaign.py reads the line).  Not on the
// real-time path: marks are taken before the loop thread starts and after it has joined.
#include <chrono>
#include <cstdio>
#include <string>
#include <utility>
#include <vector>

namespace coman::daemon {

class PhaseTimer {
 public:
  PhaseTimer() : last_(Clock::now()) {}
  // The time since the previous mark (or construction) is booked to `phase`.
  void mark(const char* phase) {
    const auto now = Clock::now();
    phases_.emplace_back(phase, std::chrono::duration<double, std::milli>(now - last_).count());
    last_ = now;
  }
  // "config 1.2 ms, models 3.4 ms, ..." in the order marked.
  std::string line() const {
    std::string s;
    char buf[64];
    for (const auto& [name, ms] : phases_) {
      std::snprintf(buf, sizeof buf, "%s%s %.3f ms", s.empty() ? "" : ", ", name, ms);
      s += buf;
    }
    return s;
  }

 private:
  using Clock = std::chrono::steady_clock;
  Clock::time_point last_;
  std::vector<std::pair<const char*, double>> phases_;
};

}  // namespace coman::daemon
