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

class FrameChecker;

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
  // Frames that arrived since the last read() but are older than the one read() returns
  // (a robot driver may deliver several per tick): the backend passes each, oldest first,
  // through `check` and returns the union of the status bits, so a single bad frame
  // followed by a good one is still seen.  Backends that keep only one frame return 0.
  virtual std::uint8_t check_skipped(FrameChecker& check) {
    (void)check;
    return 0;
  }
  // Non-null when the backend cannot go on (a simulated plant whose state went
  // non-finite): the loop goes safe and the run ends.  Text for the operator.
  virtual const char* fatal_error() const { return nullptr; }
  // Non-null once a simulated robot has fallen (its own truth: the upper body past the
  // plant's fall bounds), the reason as text; the loop latches FAULT_FALL so the log says
  // when.  A robot backend has no such truth and returns null.
  virtual const char* fallen() const { return nullptr; }
  // Robot-paced loops: blocks until a frame newer than the ones taken by the last read
  // arrives or CLOCK_MONOTONIC reaches deadline_ns; true when one arrived.  Backends
  // without frames of their own return false at once (the runner then paces by its clock).
  virtual bool wait_for_frame(std::int64_t deadline_ns) {
    (void)deadline_ns;
    return false;
  }
  // True when on_phase() remaps the state the frames report (the reduced simulator's
  // switched models), so consecutive frames across a switch are not comparable.
  virtual bool phase_switch_remaps_state() const { return false; }
};

struct HalLimits {
  double voltage = 24.0;             // V, |V| above this never reaches the backend
  double max_link_velocity = 10.0;   // rad/s, a faster link or motor reading is implausible
  double max_abs_angle = 3.2;        // rad, a reading beyond is implausible
  // rad/s^2: a velocity change between two consecutive frames implying more is a sensor
  // jump, not motion (0: no check).
  double max_link_acceleration = 0.0;
  // rad/s: the largest mismatch between the position change of two consecutive frames over
  // their interval and the mean of their velocity readings (trapezoid rule; exact for any
  // motion of constant acceleration), link and motor side.  A velocity reading the positions
  // do not confirm is a sensor jump (0: no check).
  double max_velocity_mismatch = 0.0;
  double max_ft_force = 2000.0;      // N, per force component of either foot sensor
  double max_ft_torque = 200.0;      // Nm, per torque component
  std::int64_t stale_after_us = 5000;   // no new seq for this long -> stale
  // s: the shortest plausible time between two frames, used when their utimes are closer
  // (a robot clock that did not advance); the control period is a safe choice.
  double min_frame_interval = 1e-3;
};

enum ReadStatus : std::uint8_t {
  kReadOk = 0,
  kReadNoData = 1u << 0,      // nothing received yet
  kReadStale = 1u << 1,       // same seq as before for longer than stale_after_us
  kReadNonFinite = 1u << 2,
  kReadOutOfRange = 1u << 3,
  kReadSeqGap = 1u << 4,      // seq jumped by more than 1 (frames lost); data still used
  kReadJump = 1u << 5,        // a velocity jump no physical motion makes (max_link_acceleration)
  kReadFtOutOfRange = 1u << 6,   // a foot force/torque beyond the sensor's range
};
// Status bits that mean: do not control with this frame.
inline constexpr std::uint8_t kReadBad =
    kReadNoData | kReadStale | kReadNonFinite | kReadOutOfRange | kReadJump | kReadFtOutOfRange;

// The per-frame plausibility checks, in one place: finiteness, ranges (angles, velocities,
// foot wrenches) and velocity jumps against the previous frame.  Stateful (it remembers the
// last finite frame), so every frame must pass through the same checker once, in order.
class FrameChecker {
 public:
  struct Counts {
    std::int64_t frames = 0, new_frames = 0, nonfinite = 0, out_of_range = 0, jumps = 0,
                 ft_out_of_range = 0;
  };
  explicit FrameChecker(const HalLimits& limits) : limits_(limits) {}
  // Status bits of f (kReadNonFinite, kReadOutOfRange, kReadFtOutOfRange, kReadJump).
  // A frame with the seq of the previous one is judged again on its values, not for a jump.
  std::uint8_t check(const SensorFrame& f);
  // The next frame is not compared with the previous one (a simulated world that remapped
  // its state, e.g. the reduced plant switching model).
  void reset() { have_prev_ = false; }
  const Counts& counts() const { return counts_; }

 private:
  HalLimits limits_;
  Counts counts_;
  bool have_prev_ = false;
  std::int64_t prev_seq_ = 0, prev_utime_ = 0;
  Vec6 prev_q_ = Vec6::Zero(), prev_qdot_ = Vec6::Zero(), prev_theta_ = Vec6::Zero(),
       prev_theta_dot_ = Vec6::Zero();
};

struct HalCounters {
  std::int64_t reads = 0, writes = 0;
  std::int64_t stale = 0, nonfinite = 0, out_of_range = 0, seq_gaps = 0, no_data = 0;
  std::int64_t jumps = 0, ft_out_of_range = 0;
  std::int64_t frames_checked = 0;   // new frames the checker judged (skipped ones included)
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
  void on_phase(Phase p) {
    backend_->on_phase(p);
    if (backend_->phase_switch_remaps_state()) checker_.reset();
  }
  const char* fatal_error() const { return backend_->fatal_error(); }
  const char* fallen() const { return backend_->fallen(); }
  bool wait_for_frame(std::int64_t deadline_ns) { return backend_->wait_for_frame(deadline_ns); }

 private:
  void sync_counts();

  std::unique_ptr<Backend> backend_;
  HalLimits limits_;
  FrameChecker checker_{limits_};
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
  std::uint8_t check_skipped(FrameChecker& c) override { return reader_->check_skipped(c); }
  const char* fatal_error() const override { return reader_->fatal_error(); }
  const char* fallen() const override { return reader_->fallen(); }
  bool phase_switch_remaps_state() const override { return reader_->phase_switch_remaps_state(); }
  bool wait_for_frame(std::int64_t deadline_ns) override { return reader_->wait_for_frame(deadline_ns); }
  Backend& inner() { return *reader_; }

 private:
  std::unique_ptr<Backend> reader_;
};

}  // namespace coman::hal
