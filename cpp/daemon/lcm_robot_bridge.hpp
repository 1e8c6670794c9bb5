// The LCM robot bridge: the robot HAL's backend, for a robot whose I/O process (or a
// simulator standing in for it, `coman sim-robot`) talks LCM on the robot channels
// (docs/robot_contract.md).  It owns the robot protocol: the I/O thread hands it the raw
// datagrams of the robot channels (on_message) and publishes the commands it gives back
// (pop_command); the loop side is the lock-free mailbox of hal::RobotBackend.
//
// What the bridge does with each datagram, on the I/O thread:
//   1. the checks of inbound.cpp (layout before lcm-gen's decoder, never throwing);
//   2. the joint names must be the drive order LA LK LH RH RK RA (else DRIVER_JOINT_NAMES,
//      the sample refused);
//   3. the seq of both halves of a sample: a joint_state_t and a force_torque_t with the same
//      seq make one frame, delivered when the second half arrives; a half whose partner never
//      came is dropped and counted (`unmatched`; the loop sees the gap in seq); a half with a
//      seq already delivered is a duplicate (counted; in lockstep the command that answered
//      it is sent again, so a lost command does not stall the robot); a seq below the last
//      one delivered means the robot restarted or reordered (DRIVER_SEQ_BACKWARDS, refused);
//   4. the calibration (hal/calibration.hpp), applied here and nowhere else;
//   5. the frame into the mailbox, carrying the bridge's latched driver faults.
#pragma once

#include <atomic>
#include <cstddef>
#include <cstdint>
#include <string>

#include "coman/hal/calibration.hpp"
#include "coman/hal/robot_backend.hpp"
#include "daemon_config.hpp"
#include "inbound.hpp"

namespace coman::daemon {

// The mailboxes, constructed before the RobotBackend that refers to them.
struct RobotMailboxes {
  hal::SensorMailbox sensors;
  hal::CommandQueue commands;
};

class LcmRobotBridge final : private RobotMailboxes, public hal::RobotBackend {
 public:
  explicit LcmRobotBridge(const DaemonConfig& cfg);

  const char* name() const override { return "robot"; }
  hal::CallbackReturn on_configure() override;    // checks the calibration values
  hal::CallbackReturn on_activate() override;     // from now on samples are delivered
  hal::CallbackReturn on_deactivate() override;   // no sample delivered, no command sent
  const char* error_text() const override { return error_.c_str(); }
  hal::ReturnType read(std::int64_t time_us, double period, SensorFrame& out) override;
  std::uint32_t faults() const override { return faults_.load(std::memory_order_acquire); }
  hal::DriverCounters counters() const override;

  // I/O thread.
  bool handles(const std::string& channel) const {
    return channel == sensors_channel_ || channel == ft_channel_;
  }
  // One datagram of a robot channel.  A verdict that is not ok is a refused message (the
  // caller counts it under its reason).
  Verdict on_message(const std::string& channel, const void* data, std::size_t size);
  // The next command to publish: a repeat of the last one first when the robot asked for it
  // again (lockstep), then the loop's in order.
  bool pop_command(hal::RobotCommand& c);
  // Called on the I/O thread after each command is queued by the loop (set before the run).
  using hal::RobotBackend::set_command_callback;

  const hal::Calibration& calibration() const { return calibration_; }
  bool lockstep_mode() const { return lockstep_; }

 private:
  void take_joint_state(const SensorFrame& js, bool names_ok);
  void take_ft(std::int64_t seq, const Wrench& left, const Wrench& right);
  // Both halves of `seq` present: calibrate and deliver.
  void deliver();
  // A half with this seq arrived: false (and counted) when it is a duplicate or goes back.
  bool seq_is_new(std::int64_t seq);
  void latch(std::uint32_t fault) { faults_.fetch_or(fault, std::memory_order_acq_rel); }

  std::string sensors_channel_, ft_channel_;
  hal::Calibration calibration_;
  double max_ft_force_, max_ft_torque_;
  bool lockstep_;
  std::string error_;
  std::atomic<bool> active_{false};
  std::atomic<std::uint32_t> faults_{0};
  // I/O thread: the sample being assembled.
  SensorFrame js_;                 // joint-state half (valid when have_js_)
  Wrench ft_left_ = Wrench::Zero(), ft_right_ = Wrench::Zero();
  std::int64_t js_seq_ = 0, ft_seq_ = 0;
  bool have_js_ = false, have_ft_ = false;
  std::int64_t delivered_seq_ = -1;
  // Counters (I/O thread writes, others read).
  std::atomic<std::int64_t> samples_{0}, unmatched_{0}, duplicates_{0}, refused_{0}, resent_{0};
  // Lockstep: the last command published, sent again when its frame comes again.
  hal::RobotCommand last_sent_;
  bool have_sent_ = false, resend_ = false;
};

}  // namespace coman::daemon
