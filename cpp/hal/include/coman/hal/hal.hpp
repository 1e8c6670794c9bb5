// Hardware abstraction: a backend interface with a lifecycle (configure, activate,
// deactivate, error) and read/write given the time and period, in the shape of
// ros2_control's SystemInterface, and a non-virtual wrapper `Hal` that the daemon calls
// every tick.  The wrapper timestamps, checks finiteness, freshness and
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

// The lifecycle of a hardware interface, as ros2_control's SystemInterface has it:
//   Unconfigured --configure--> Inactive --activate--> Active --deactivate--> Inactive
//   any state --(a failed transition, or read/write returning Error)--> Error
// configure: check the driver's own parameters, open what it needs (no motion);
// activate: from now on frames are taken and commands are sent; deactivate: no command is
// sent any more (the daemon has ramped to 0 V first).  Error is left only by restarting
// the daemon: the loop has gone safe on the driver fault and a driver that failed cannot be
// trusted to have recovered by itself (docs/robot_contract.md).
enum class HalState : std::uint8_t { Unconfigured = 0, Inactive = 1, Active = 2, Error = 3 };
const char* hal_state_name(HalState s);
enum class CallbackReturn : std::uint8_t { Success = 0, Failure = 1, Error = 2 };
enum class ReturnType : std::uint8_t { Ok = 0, NoData = 1, Error = 2 };

// Named driver faults, carried in every frame the driver returns (SensorFrame::driver_faults,
// as libfranka's RobotState carries its errors) and latched by the driver for the run.  Any
// of them makes the loop go safe (FAULT_DRIVER); the daemon prints them by name at exit and
// publishes them in every status (controller_status_t.driver_faults).
enum DriverFault : std::uint32_t {
  kDriverJointNames = 1u << 0,    // a joint_state_t whose joint_name is not LA LK LH RH RK RA (refused)
  kDriverSeqBackwards = 1u << 1,  // a sample whose seq is below one already taken: the driver
                                  // restarted or frames were reordered (refused)
  kDriverRobotSilent = 1u << 2,   // lockstep: no frame for robot_hal.lockstep_timeout (the robot is gone)
  kDriverLifecycle = 1u << 3,     // a lifecycle transition failed, or read/write while not active
  kDriverError = 1u << 4,         // the backend's read or write returned Error (its on_error ran)
};
inline constexpr int kDriverFaultBits = 5;
// "joint_names", "seq_backwards", ... for bit index i (0 .. kDriverFaultBits-1).
const char* driver_fault_name(int bit);
// The names of the set bits joined by ',' ("" for none).  Allocates: not for the loop thread.
std::string driver_fault_names(std::uint32_t faults);

// What a driver counts besides its faults (read by the daemon at exit and by the tests).
struct DriverCounters {
  std::int64_t samples = 0;      // complete samples delivered to the HAL
  std::int64_t unmatched = 0;    // half samples dropped: a joint state whose FT never came, or the reverse
  std::int64_t duplicates = 0;   // a half sample received again with a seq already taken
  std::int64_t refused = 0;      // samples refused for a driver fault (joint names, seq backwards)
  std::int64_t resent = 0;       // lockstep: commands sent again for a frame the robot repeated
};

// The simulator's side of a backend, which a hardware driver does not have: the reduced
// plant's switched models follow the controller's phase, and a simulated robot knows when
// it has fallen.  Backend::simulator() returns it (null for a robot).
class SimulatorExtension {
 public:
  virtual ~SimulatorExtension() = default;
  // The controller switched support phase.  The reduced simulator switches its model with
  // it (its world has no contacts); a contact simulator ignores it.
  virtual void on_phase(Phase) {}
  // True when on_phase() remaps the state the frames report (the reduced simulator's
  // switched models), so consecutive frames across a switch are not comparable.
  virtual bool phase_switch_remaps_state() const { return false; }
  // Non-null once the simulated robot has fallen (its own truth: the upper body past the
  // plant's fall bounds), the reason as text; the loop latches FAULT_FALL so the log says when.
  virtual const char* fallen() const { return nullptr; }
};

// A hardware interface (ros2_control's SystemInterface shape): lifecycle callbacks, then
// read(time, period) and write(time, period) once per tick from the loop thread.  Nothing
// in read/write may allocate, lock or block (wait_for_frame excepted, which the runner
// calls between ticks).
class Backend {
 public:
  virtual ~Backend() = default;
  virtual const char* name() const = 0;
  // Lifecycle transitions (off the loop thread, before and after the run).  A Failure or
  // Error puts the HAL in HalState::Error; error_text() then says why.
  virtual CallbackReturn on_configure() { return CallbackReturn::Success; }
  virtual CallbackReturn on_activate() { return CallbackReturn::Success; }
  virtual CallbackReturn on_deactivate() { return CallbackReturn::Success; }
  // Called once when the HAL enters Error (a failed transition or an Error from read/write):
  // put the hardware in its safest state.
  virtual CallbackReturn on_error() { return CallbackReturn::Success; }
  virtual const char* error_text() const { return ""; }
  // Fills `out` with the newest sample at loop time `time_us` (period: s since the last
  // read); NoData when no sample has arrived yet; Error when the driver cannot deliver.
  // The sample's driver_faults carry the driver's latched faults.
  virtual ReturnType read(std::int64_t time_us, double period, SensorFrame& out) = 0;
  // Sends six drive voltages (already checked and saturated by Hal).  Error on failure.
  virtual ReturnType write(std::int64_t time_us, double period, const Vec6& volts) = 0;
  virtual DriverCounters counters() const { return {}; }
  // The driver's latched DriverFault bits now (also when no frame gets through).
  virtual std::uint32_t faults() const { return 0; }
  // True when the backend advances its own world per write (the simulator in lockstep).
  virtual bool lockstep() const { return false; }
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
  // Robot-paced loops: blocks until a frame newer than the ones taken by the last read
  // arrives or CLOCK_MONOTONIC reaches deadline_ns; true when one arrived.  Backends
  // without frames of their own return false at once (the runner then paces by its clock).
  virtual bool wait_for_frame(std::int64_t deadline_ns) {
    (void)deadline_ns;
    return false;
  }
  // The simulator-only interface (null for hardware).
  virtual SimulatorExtension* simulator() { return nullptr; }
  const SimulatorExtension* simulator() const { return const_cast<Backend*>(this)->simulator(); }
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
  kReadDriverFault = 1u << 7,    // the driver reports a fault (SensorFrame::driver_faults) or is in Error
};
// Status bits that mean: do not control with this frame.
inline constexpr std::uint8_t kReadBad = kReadNoData | kReadStale | kReadNonFinite | kReadOutOfRange | kReadJump |
                                         kReadFtOutOfRange | kReadDriverFault;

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
  // Auto: configured and activated here, as a simulator in-process needs (tests, benches,
  // Python).  Manual: Unconfigured; the daemon steps configure() and activate() itself and
  // reports a failure by name before the loop starts.
  enum class Start { Auto, Manual };
  Hal(std::unique_ptr<Backend> backend, const HalLimits& limits, Start start = Start::Auto);

  // Lifecycle transitions; false (and the state Error, error_text() saying why) on failure.
  bool configure();
  bool activate();
  bool deactivate();
  HalState state() const { return state_; }
  // Why the last transition, read or write failed ("" when none did).
  const char* error_text() const { return backend_->error_text(); }

  // Reads into `out`; stamps `out.utime` with now_us when the backend did not.  Returns a
  // ReadStatus bit set; anything but kReadOk / kReadSeqGap means: do not control with it.
  // Outside Active: kReadNoData | kReadDriverFault (kDriverLifecycle), the backend not asked.
  std::uint8_t read(SensorFrame& out, std::int64_t now_us);
  // Non-finite entries become 0 and |V| is clamped to the limit before the backend sees
  // them (counted); returns false when the backend reports a failure or the HAL is not
  // active.  In Error the command still goes to the backend: it is the loop's safe output.
  bool write(const Vec6& volts);

  const HalCounters& counters() const { return counters_; }
  // The driver's latched faults (DriverFault bits): the newest frame's and the HAL's own.
  std::uint32_t driver_faults() const { return driver_faults_; }
  DriverCounters driver_counters() const { return backend_->counters(); }
  Backend& backend() { return *backend_; }
  const char* name() const { return backend_->name(); }
  bool lockstep() const { return backend_->lockstep(); }
  const HalLimits& limits() const { return limits_; }
  // The simulator's concerns, forwarded when the backend is a simulator (no-ops for hardware).
  void on_phase(Phase p) {
    if (SimulatorExtension* s = backend_->simulator()) {
      s->on_phase(p);
      if (s->phase_switch_remaps_state()) checker_.reset();
    }
  }
  const char* fallen() const {
    const SimulatorExtension* s = backend_->simulator();
    return s ? s->fallen() : nullptr;
  }
  const char* fatal_error() const { return backend_->fatal_error(); }
  bool wait_for_frame(std::int64_t deadline_ns) { return backend_->wait_for_frame(deadline_ns); }
  // Lockstep: the runner waited robot_hal.lockstep_timeout for a frame in vain; the robot is
  // gone (DRIVER_ROBOT_SILENT, Error).  Off the loop's tick, between ticks.
  void robot_silent() { enter_error(kDriverRobotSilent); }

 private:
  void sync_counts();
  bool transition(CallbackReturn r, HalState to);
  void enter_error(std::uint32_t fault);

  std::unique_ptr<Backend> backend_;
  HalLimits limits_;
  FrameChecker checker_{limits_};
  HalCounters counters_;
  HalState state_ = HalState::Unconfigured;
  std::uint32_t driver_faults_ = 0;
  std::int64_t last_seq_ = -1;
  std::int64_t last_new_us_ = -1;
  std::int64_t last_read_us_ = -1, last_write_us_ = -1;
};

// Reads from another backend, commands zero volts: for bring-up.
class IdleBackend final : public Backend {
 public:
  explicit IdleBackend(std::unique_ptr<Backend> reader) : reader_(std::move(reader)) {}
  const char* name() const override { return "idle"; }
  CallbackReturn on_configure() override { return reader_->on_configure(); }
  CallbackReturn on_activate() override { return reader_->on_activate(); }
  CallbackReturn on_deactivate() override { return reader_->on_deactivate(); }
  CallbackReturn on_error() override { return reader_->on_error(); }
  const char* error_text() const override { return reader_->error_text(); }
  ReturnType read(std::int64_t t, double period, SensorFrame& out) override { return reader_->read(t, period, out); }
  ReturnType write(std::int64_t t, double period, const Vec6&) override {
    return reader_->write(t, period, Vec6::Zero());
  }
  DriverCounters counters() const override { return reader_->counters(); }
  bool lockstep() const override { return reader_->lockstep(); }
  std::uint8_t check_skipped(FrameChecker& c) override { return reader_->check_skipped(c); }
  const char* fatal_error() const override { return reader_->fatal_error(); }
  bool wait_for_frame(std::int64_t deadline_ns) override { return reader_->wait_for_frame(deadline_ns); }
  SimulatorExtension* simulator() override { return reader_->simulator(); }
  Backend& inner() { return *reader_; }

 private:
  std::unique_ptr<Backend> reader_;
};

}  // namespace coman::hal
