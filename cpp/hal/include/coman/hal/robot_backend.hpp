// The robot-driver boundary.  The robot's I/O process publishes sensor frames and takes
// voltage commands over LCM; the daemon's I/O thread decodes the frames into `sensors`
// and publishes what arrives in `commands`.  This backend only touches the two lock-free
// structures, so the real-time loop does no I/O of its own.  Staleness and sequence gaps
// are detected by the Hal wrapper (hal.hpp) from the frames' seq.
#pragma once

#include "coman/hal/hal.hpp"
#include "coman/hal/lockfree.hpp"

namespace coman::hal {

struct RobotCommand {
  std::int64_t seq = 0;
  std::int64_t sensor_seq = 0;
  Vec6 volts = Vec6::Zero();
};

using SensorMailbox = LatestValue<SensorFrame>;
using CommandQueue = SpscQueue<RobotCommand, 64>;

class RobotBackend final : public Backend {
 public:
  RobotBackend(SensorMailbox& sensors, CommandQueue& commands)
      : sensors_(sensors), commands_(commands) {}
  const char* name() const override { return "robot"; }
  bool read(SensorFrame& out) override {
    sensors_.read(last_);
    if (!sensors_.has_value()) return false;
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
  SensorFrame last_;
  std::int64_t seq_ = 0;
};

}  // namespace coman::hal
