// Hardware abstraction: a tiny backend interface (read sensors, write voltages), in the
// spirit of ros2_control's SystemInterface, and a non-virtual wrapper `Hal` that the
// daemon calls every tick.  The wrapper timestamps, checks finiteness, freshness and
// ranges, refuses to pass a non-finite or out-of-range voltage to the backend, and counts
// faults.  Nothing here allocates after construction.
#pragma once

#include <cstdint>
#include <memory>
#include <string>

#include "coman/core/flexible_joint.hpp"
#include "coman/core/sensor_frame.hpp"

namespace coman::hal {

class Backend {
 public:
  virtual ~Backend() = default;
  virtual const char* name() const = 0;
  // Fills `out` with the newest sample; false when no sample has arrived yet.
  virtual bool read(SensorFrame& out) = 0;
  // Sends six drive voltages (already checked and saturated by Hal).  False on failure.
  virtual bool write(const Vec6& volts) = 0;
  // True when the backend advances its own world per write (the simulator in lockstep).
  virtual bool lockstep() const { return false; }
  // The controller switched support phase.  The reduced simulator switches its model with
  // it (its world has no contacts); a robot or a contact simulator ignores it.
  virtual void on_phase(Phase) {}
};

struct HalLimits {
  double voltage = 24.0;             // V, |V| above this never reaches the backend
  double max_link_velocity = 10.0;   // rad/s, a faster reading is implausible
  double max_abs_angle = 3.2;        // rad, a reading beyond is implausible
  std::int64_t stale_after_us = 5000;   // no new seq for this long -> stale
};

enum ReadStatus : std::uint8_t {
  kReadOk = 0,
  kReadNoData = 1u << 0,      // nothing received yet
  kReadStale = 1u << 1,       // same seq as before for longer than stale_after_us
  kReadNonFinite = 1u << 2,
  kReadOutOfRange = 1u << 3,
  kReadSeqGap = 1u << 4,      // seq jumped by more than 1 (frames lost); data still used
};

struct HalCounters {
  std::int64_t reads = 0, writes = 0;
  std::int64_t stale = 0, nonfinite = 0, out_of_range = 0, seq_gaps = 0, no_data = 0;
  std::int64_t write_refused = 0, write_failed = 0, write_clamped = 0;
};

class Hal {
 public:
  Hal(std::unique_ptr<Backend> backend, const HalLimits& limits);

  // Reads into `out`; stamps `out.utime` with now_us when the backend did not.  Returns a
  // ReadStatus bit set; anything but kReadOk / kReadSeqGap means: do not control with it.
  std::uint8_t read(SensorFrame& out, std::int64_t now_us);
  // Non-finite entries become 0 and |V| is clamped to the limit before the backend sees
  // them (counted); returns false when the backend reports a failure.
  bool write(const Vec6& volts);

  const HalCounters& counters() const { return counters_; }
  Backend& backend() { return *backend_; }
  const char* name() const { return backend_->name(); }
  bool lockstep() const { return backend_->lockstep(); }
  const HalLimits& limits() const { return limits_; }
  void on_phase(Phase p) { backend_->on_phase(p); }

 private:
  std::unique_ptr<Backend> backend_;
  HalLimits limits_;
  HalCounters counters_;
  std::int64_t last_seq_ = -1;
  std::int64_t last_new_us_ = -1;
};

// Reads from another backend, commands zero volts: for bring-up.
class IdleBackend final : public Backend {
 public:
  explicit IdleBackend(std::unique_ptr<Backend> reader) : reader_(std::move(reader)) {}
  const char* name() const override { return "idle"; }
  bool read(SensorFrame& out) override { return reader_->read(out); }
  bool write(const Vec6&) override { return reader_->write(Vec6::Zero()); }
  bool lockstep() const override { return reader_->lockstep(); }
  void on_phase(Phase p) override { reader_->on_phase(p); }
  Backend& inner() { return *reader_; }

 private:
  std::unique_ptr<Backend> reader_;
};

}  // namespace coman::hal
