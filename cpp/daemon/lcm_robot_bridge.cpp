#include "lcm_robot_bridge.hpp"

namespace coman::daemon {

LcmRobotBridge::LcmRobotBridge(const DaemonConfig& cfg)
    : hal::RobotBackend(RobotMailboxes::sensors, RobotMailboxes::commands),
      sensors_channel_(cfg.channels.robot_sensors),
      ft_channel_(cfg.channels.robot_ft),
      calibration_(cfg.calibration),
      max_ft_force_(cfg.max_ft_force),
      max_ft_torque_(cfg.max_ft_torque),
      lockstep_(cfg.lockstep) {}

hal::CallbackReturn LcmRobotBridge::on_configure() {
  const std::string why = calibration_.check(max_ft_force_, max_ft_torque_);
  if (!why.empty()) {
    error_ = "robot_hal.calibration." + why;
    return hal::CallbackReturn::Failure;
  }
  return hal::CallbackReturn::Success;
}

hal::CallbackReturn LcmRobotBridge::on_activate() {
  active_.store(true, std::memory_order_release);
  return hal::CallbackReturn::Success;
}

hal::CallbackReturn LcmRobotBridge::on_deactivate() {
  active_.store(false, std::memory_order_release);
  return hal::CallbackReturn::Success;
}

hal::ReturnType LcmRobotBridge::read(std::int64_t time_us, double period, SensorFrame& out) {
  const hal::ReturnType r = hal::RobotBackend::read(time_us, period, out);
  if (r == hal::ReturnType::Ok) out.driver_faults |= faults();
  return r;
}

hal::DriverCounters LcmRobotBridge::counters() const {
  hal::DriverCounters c;
  c.samples = samples_.load(std::memory_order_relaxed);
  c.unmatched = unmatched_.load(std::memory_order_relaxed);
  c.duplicates = duplicates_.load(std::memory_order_relaxed);
  c.refused = refused_.load(std::memory_order_relaxed);
  c.resent = resent_.load(std::memory_order_relaxed);
  return c;
}

Verdict LcmRobotBridge::on_message(const std::string& channel, const void* data, std::size_t size) {
  if (channel == sensors_channel_) {
    SensorFrame f;
    bool names_ok = true;
    const Verdict v = decode_joint_state(data, size, f, &names_ok);
    if (v.ok()) take_joint_state(f, names_ok);
    return v;
  }
  SensorFrame ft;
  std::int64_t seq = 0;
  const Verdict v = decode_force_torque(data, size, ft, seq);
  if (v.ok()) take_ft(seq, ft.ft_left, ft.ft_right);
  return v;
}

bool LcmRobotBridge::seq_is_new(std::int64_t seq) {
  if (seq > delivered_seq_) return true;
  if (seq == delivered_seq_) {
    duplicates_.fetch_add(1, std::memory_order_relaxed);
    // Lockstep: the robot sent its frame again because the command answering it did not
    // arrive; that command goes out again (the loop answered the frame once already).
    if (lockstep_ && have_sent_ && last_sent_.sensor_seq == seq) resend_ = true;
    return false;
  }
  latch(hal::kDriverSeqBackwards);
  refused_.fetch_add(1, std::memory_order_relaxed);
  return false;
}

void LcmRobotBridge::take_joint_state(const SensorFrame& f, bool names_ok) {
  if (!active_.load(std::memory_order_acquire)) return;
  if (!names_ok) {
    latch(hal::kDriverJointNames);
    refused_.fetch_add(1, std::memory_order_relaxed);
    return;
  }
  if (!seq_is_new(f.seq)) return;
  if (have_js_ && js_seq_ != f.seq) unmatched_.fetch_add(1, std::memory_order_relaxed);   // its FT never came
  if (have_ft_ && ft_seq_ < f.seq) {   // an FT half older than this sample: its joint state never came
    unmatched_.fetch_add(1, std::memory_order_relaxed);
    have_ft_ = false;
  }
  js_ = f;
  js_seq_ = f.seq;
  have_js_ = true;
  if (have_ft_ && ft_seq_ == js_seq_) deliver();
}

void LcmRobotBridge::take_ft(std::int64_t seq, const Wrench& left, const Wrench& right) {
  if (!active_.load(std::memory_order_acquire)) return;
  if (!seq_is_new(seq)) return;
  if (have_ft_ && ft_seq_ != seq) unmatched_.fetch_add(1, std::memory_order_relaxed);
  if (have_js_ && js_seq_ < seq) {
    unmatched_.fetch_add(1, std::memory_order_relaxed);
    have_js_ = false;
  }
  ft_left_ = left;
  ft_right_ = right;
  ft_seq_ = seq;
  have_ft_ = true;
  if (have_js_ && js_seq_ == ft_seq_) deliver();
}

void LcmRobotBridge::deliver() {
  SensorFrame f = js_;
  f.ft_left = ft_left_;
  f.ft_right = ft_right_;
  calibration_.apply(f);   // the one place raw readings become the controllers' frame
  f.driver_faults = faults();
  delivered_seq_ = f.seq;
  have_js_ = have_ft_ = false;
  samples_.fetch_add(1, std::memory_order_relaxed);
  RobotMailboxes::sensors.write(f);
}

bool LcmRobotBridge::pop_command(hal::RobotCommand& c) {
  if (resend_) {
    resend_ = false;
    resent_.fetch_add(1, std::memory_order_relaxed);
    c = last_sent_;
    return true;
  }
  // Every command the loop queued goes out, the last ones of the shutdown ramp included
  // (after deactivate the Hal queues none).
  if (!RobotMailboxes::commands.pop(c)) return false;
  last_sent_ = c;
  have_sent_ = true;
  return true;
}

}  // namespace coman::daemon
