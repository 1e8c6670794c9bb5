// Records that cross between the real-time loop and the I/O thread through the bounded
// lock-free queues (cpp/hal/lockfree.hpp).  Plain values, no heap.
#pragma once

#include <atomic>
#include <cstdint>

#include "coman/core/controller.hpp"
#include "coman/core/reference.hpp"
#include "coman/core/sensor_frame.hpp"
#include "coman/hal/lockfree.hpp"
#include "inbound_reject.hpp"
#include "mode.hpp"

namespace coman::daemon {


enum Command : std::int8_t { kCmdHeartbeat = 0, kCmdSetMode = 1, kCmdSetSetpoint = 2,
                             kCmdSetController = 3, kCmdEstop = 4, kCmdReset = 5 };

// Fault bits (controller_status_t FAULT_*).  What each one makes the loop do is decided in
// one place, safety_policy.hpp.
enum Fault : std::int32_t {
  kFaultSensorNonFinite = 1,     // a frame with NaN/Inf, or an angle/velocity out of range
  kFaultSensorStale = 2,         // no new frame for watchdog.sensor_timeout
  kFaultJointLimit = 4,          // the joint-limit soft stop is acting (live, not latched)
  kFaultWatchdog = 8,            // the operator went silent (hold, then damp)
  kFaultEstop = 16,
  kFaultHalWrite = 32,           // the backend refused a command
  kFaultController = 64,         // the controller could not compute a finite output
  kFaultFall = 128,
  kFaultSwitchCondition = 256,   // eq. (27) violated at a switch (a warning)
  kFaultJointBeyondLimit = 512,  // a joint past its URDF limit + limits.joint_limit_tolerance
  kFaultSensorJump = 1024,       // a velocity jump beyond limits.max_link_acceleration
  kFaultFtRange = 2048,          // a foot force/torque beyond limits.max_ft_force/torque
  kFaultPlant = 4096,            // the backend cannot go on (simulated plant diverged)
  kFaultDriver = 8192,           // the HAL's driver reports a named fault (hal.hpp DriverFault) or is in Error
};
// Each fault bit's name (controller_status_t FAULT_*, lower case): status read-outs.
struct FaultName {
  std::int32_t bit;
  const char* name;
};
inline constexpr FaultName kFaultNames[] = {
    {kFaultSensorNonFinite, "sensor_nonfinite"}, {kFaultSensorStale, "sensor_stale"},
    {kFaultJointLimit, "joint_limit"},           {kFaultWatchdog, "watchdog"},
    {kFaultEstop, "estop"},                      {kFaultHalWrite, "hal_write"},
    {kFaultController, "controller"},            {kFaultFall, "fall"},
    {kFaultSwitchCondition, "switch_condition"}, {kFaultJointBeyondLimit, "joint_beyond_limit"},
    {kFaultSensorJump, "sensor_jump"},           {kFaultFtRange, "ft_range"},
    {kFaultPlant, "plant"}};

struct InboundMsg {
  enum Kind : std::int8_t { kOperator = 0, kReference = 1, kGains = 2 } kind = kOperator;
  std::int64_t utime = 0, seq = 0;
  std::int64_t run_id = 0;   // the run the sender addressed
  // operator command
  std::int8_t command = 0, mode = 0, controller = 0;
  bool tracking = true;
  Vec6 setpoint = Vec6::Zero();
  // streamed reference
  JointReference reference;
  std::int8_t phase = 0;
  // gains update
  std::int8_t gains_phase = 0, gains_controller = 0;
  PhaseGains gains;
};

struct TickRecord {
  std::int64_t utime = 0, seq = 0;
  SensorFrame frame;
  Vec6 volts = Vec6::Zero();
  std::uint8_t saturated = 0, slew_limited = 0;
  std::int8_t mode = 0;
  // What the controller used (walk_state_t).
  std::int8_t phase = 0;
  Vec6 q_d = Vec6::Zero(), qd_d = Vec6::Zero();
  double com_x_d = 0, com_x = 0, com_z = 0, cop_x = 0, support_sole_x = 0, margin = 0, jump = 0;
  bool cop_valid = false;
};

struct StatusRecord {
  std::int64_t utime = 0, seq = 0;
  std::int8_t phase = 0, controller = 0, mode = 0;
  bool tracking = false;
  double cop_x = 0.0;
  bool cop_valid = false;
  double switching_margin = 0.0;
  std::int64_t switch_count = 0;
  double last_switch_voltage_jump = 0.0;
  double period_p50_us = 0, period_p99_us = 0, period_max_us = 0, jitter_p99_us = 0;
  double compute_p50_us = 0, compute_p99_us = 0, compute_max_us = 0;
  std::int64_t deadline_misses = 0, ticks = 0;
  std::int32_t fault_flags = 0;
  std::int64_t rejected_messages = 0, sensor_gaps = 0;
  std::uint8_t saturated_mask = 0;
  std::uint8_t hal_state = 0;        // hal::HalState
  std::uint32_t driver_faults = 0;   // hal::DriverFault bits
};

struct AckRecord {
  std::int64_t utime = 0, request_seq = 0;
  bool accepted = false;
  char reason[120] = {0};
};

struct Queues {
  hal::SpscQueue<InboundMsg, 256> inbox;       // I/O -> loop
  hal::SpscQueue<TickRecord, 8192> ticks;      // loop -> I/O (state, ft, command)
  hal::SpscQueue<StatusRecord, 64> status;     // loop -> I/O
  hal::SpscQueue<AckRecord, 64> acks;          // loop -> I/O
  std::atomic<std::int64_t> rejected{0};       // messages the I/O thread refused
  std::atomic<std::int64_t> rejected_by[kRejectReasons]{};   // the same, per Reject reason
  std::atomic<std::int64_t> dropped_records{0};// records the loop could not queue

  // I/O thread only: one refused message, counted in the total and under its reason.
  void count_reject(Reject r) {
    rejected.fetch_add(1, std::memory_order_relaxed);
    rejected_by[static_cast<int>(r)].fetch_add(1, std::memory_order_relaxed);
  }
};

}  // namespace coman::daemon
