// The robot-driver boundary.  The robot's I/O process publishes sensor frames and takes
// voltage commands over LCM; the daemon's I/O thread decodes the frames into `sensors`
// and publishes what arrives in `commands`.  This backend only touches the two lock-free
// structures, so the real-time loop does no I/O of its own.  Staleness and sequence gaps
// are detected by the Hal wrapper (hal.hpp) from the frames' seq.  Every frame that
// arrives is checked (check_skipped), not only the newest: a single bad frame followed by
// a good one within one tick still trips the fault.
#pragma once

#include "coman/hal/hal.hpp"
#include "coman/hal/lockfree.hpp"

namespace coman::hal {

struct RobotCommand {
  std::int64_t seq = 0;
  std::int64_t sensor_seq = 0;
  Vec6 volts = Vec6::Zero();
};

// Every frame the bridge decodes, in arrival order, bounded.  A frame that does not fit
// is dropped and counted; the loop sees the gap in seq.
class SensorMailbox {
 public:
  void write(const SensorFrame& f) {
    if (!frames_.push(f)) dropped_.fetch_add(1, std::memory_order_relaxed);
  }
  bool pop(SensorFrame& f) { return frames_.pop(f); }
  std::int64_t dropped() const { return dropped_.load(std::memory_order_relaxed); }

 private:
  SpscQueue<SensorFrame, 64> frames_;
  std::atomic<std::int64_t> dropped_{0};
};
using CommandQueue = SpscQueue<RobotCommand, 64>;

class RobotBackend final : public Backend {
 public:
  RobotBackend(SensorMailbox& sensors, CommandQueue& commands)
      : sensors_(sensors), commands_(commands) {}
  const char* name() const override { return "robot"; }
  // Takes every frame queued since the last tick; all but the newest through `check`.
  std::uint8_t check_skipped(FrameChecker& check) override {
    std::uint8_t st = 0;
    while (sensors_.pop(incoming_)) {
      if (have_pending_) st |= check.check(pending_);
      pending_ = incoming_;
      have_pending_ = true;
    }
    return st;
  }
  // The newest frame (check_skipped, which the Hal calls first, took it off the queue).
  bool read(SensorFrame& out) override {
    if (have_pending_) {
      last_ = pending_;
      have_pending_ = false;
      have_last_ = true;
    }
    if (!have_last_) return false;
    out = last_;
    return true;
  }
  bool write(const Vec6& volts) override {
    RobotCommand c;
    c.seq = ++seq_;
    c.sensor_seq = last_.seq;
    c.volts = volts;
    return commands_.push(c);   // full queue: the I/O thread is not keeping up
  }

 private:
  SensorMailbox& sensors_;
  CommandQueue& commands_;
  SensorFrame last_, pending_, incoming_;
  bool have_last_ = false, have_pending_ = false;
  std::int64_t seq_ = 0;
};

}  // namespace coman::hal
