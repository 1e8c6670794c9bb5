#include "coman/hal/hal.hpp"

#include <algorithm>
#include <cmath>

namespace coman::hal {

std::uint8_t FrameChecker::check(const SensorFrame& f) {
  const bool fresh = !have_prev_ || f.seq != prev_seq_;
  ++counts_.frames;
  if (fresh) ++counts_.new_frames;
  if (!f.all_finite()) {   // nothing else can be judged; the previous frame is kept
    if (fresh) ++counts_.nonfinite;
    return kReadNonFinite;
  }
  std::uint8_t st = kReadOk;
  const HalLimits& l = limits_;
  if (f.q.cwiseAbs().maxCoeff() > l.max_abs_angle || f.theta.cwiseAbs().maxCoeff() > l.max_abs_angle ||
      f.qdot.cwiseAbs().maxCoeff() > l.max_link_velocity ||
      f.theta_dot.cwiseAbs().maxCoeff() > l.max_link_velocity)
    st |= kReadOutOfRange;
  if (f.ft_left.head<3>().cwiseAbs().maxCoeff() > l.max_ft_force ||
      f.ft_right.head<3>().cwiseAbs().maxCoeff() > l.max_ft_force ||
      f.ft_left.tail<3>().cwiseAbs().maxCoeff() > l.max_ft_torque ||
      f.ft_right.tail<3>().cwiseAbs().maxCoeff() > l.max_ft_torque)
    st |= kReadFtOutOfRange;
  // Velocity jumps: only between frames that are new samples (the robot bridge may deliver
  // the same sample twice, once per message it is assembled from).
  if (have_prev_ && f.seq != prev_seq_) {
    const double dt = std::max(1e-6 * static_cast<double>(f.utime - prev_utime_), l.min_frame_interval);
    if (l.max_link_acceleration > 0.0) {
      const double dv = std::max((f.qdot - prev_qdot_).cwiseAbs().maxCoeff(),
                                 (f.theta_dot - prev_theta_dot_).cwiseAbs().maxCoeff());
      if (dv > l.max_link_acceleration * dt) st |= kReadJump;
    }
    if (l.max_velocity_mismatch > 0.0) {
      const double link = ((f.q - prev_q_) / dt - 0.5 * (f.qdot + prev_qdot_)).cwiseAbs().maxCoeff();
      const double motor =
          ((f.theta - prev_theta_) / dt - 0.5 * (f.theta_dot + prev_theta_dot_)).cwiseAbs().maxCoeff();
      if (std::max(link, motor) > l.max_velocity_mismatch) st |= kReadJump;
    }
  }
  if (fresh) {
    if (st & kReadOutOfRange) ++counts_.out_of_range;
    if (st & kReadFtOutOfRange) ++counts_.ft_out_of_range;
    if (st & kReadJump) ++counts_.jumps;
    have_prev_ = true;
    prev_seq_ = f.seq;
    prev_utime_ = f.utime;
    prev_q_ = f.q;
    prev_qdot_ = f.qdot;
    prev_theta_ = f.theta;
    prev_theta_dot_ = f.theta_dot;
  }
  return st;
}

const char* hal_state_name(HalState s) {
  switch (s) {
    case HalState::Unconfigured: return "unconfigured";
    case HalState::Inactive: return "inactive";
    case HalState::Active: return "active";
    case HalState::Error: return "error";
  }
  return "unknown";
}

const char* driver_fault_name(int bit) {
  static const char* const names[kDriverFaultBits] = {"joint_names", "seq_backwards", "robot_silent", "lifecycle",
                                                      "driver_error"};
  return bit >= 0 && bit < kDriverFaultBits ? names[bit] : "unnamed";
}

std::string driver_fault_names(std::uint32_t faults) {
  std::string s;
  for (int i = 0; i < 32; ++i)
    if (faults & (1u << i)) s += (s.empty() ? "" : ",") + std::string(driver_fault_name(i));
  return s;
}

Hal::Hal(std::unique_ptr<Backend> backend, const HalLimits& limits, Start start)
    : backend_(std::move(backend)), limits_(limits), checker_(limits_) {
  if (start == Start::Auto) {
    configure();
    activate();
  }
}

void Hal::enter_error(std::uint32_t fault) {
  driver_faults_ |= fault;
  if (state_ == HalState::Error) return;
  state_ = HalState::Error;
  backend_->on_error();
}

bool Hal::transition(CallbackReturn r, HalState to) {
  if (r == CallbackReturn::Success) {
    state_ = to;
    return true;
  }
  enter_error(kDriverLifecycle);
  return false;
}

bool Hal::configure() {
  if (state_ != HalState::Unconfigured) return false;
  return transition(backend_->on_configure(), HalState::Inactive);
}

bool Hal::activate() {
  if (state_ != HalState::Inactive) return false;
  return transition(backend_->on_activate(), HalState::Active);
}

bool Hal::deactivate() {
  if (state_ != HalState::Active) return false;
  return transition(backend_->on_deactivate(), HalState::Inactive);
}

void Hal::sync_counts() {
  const FrameChecker::Counts& c = checker_.counts();
  counters_.frames_checked = c.new_frames;
  counters_.nonfinite = c.nonfinite;
  counters_.out_of_range = c.out_of_range;
  counters_.jumps = c.jumps;
  counters_.ft_out_of_range = c.ft_out_of_range;
}

std::uint8_t Hal::read(SensorFrame& out, std::int64_t now_us) {
  ++counters_.reads;
  if (state_ != HalState::Active && state_ != HalState::Error) {
    driver_faults_ |= kDriverLifecycle;   // read before activate or after deactivate
    ++counters_.no_data;
    return kReadNoData | kReadDriverFault;
  }
  const double period = last_read_us_ < 0 ? limits_.min_frame_interval : 1e-6 * static_cast<double>(now_us - last_read_us_);
  last_read_us_ = now_us;
  // Frames older than the newest, each through the same checks (a robot driver may have
  // delivered several since the last tick).
  std::uint8_t skipped = backend_->check_skipped(checker_);
  const ReturnType r = backend_->read(now_us, period, out);
  if (r == ReturnType::Error) enter_error(kDriverError);
  driver_faults_ |= backend_->faults();
  if (r != ReturnType::Ok) {
    ++counters_.no_data;
    sync_counts();
    return kReadNoData | skipped | (driver_faults_ ? kReadDriverFault : 0);
  }
  if (out.utime == 0) out.utime = now_us;
  driver_faults_ |= out.driver_faults | backend_->faults();
  if (driver_faults_ && state_ == HalState::Active) enter_error(0);   // a faulty driver is in Error
  out.driver_faults = driver_faults_;
  std::uint8_t st = driver_faults_ ? kReadDriverFault : kReadOk;
  if (out.seq != last_seq_) {
    if (last_seq_ >= 0 && out.seq > last_seq_ + 1) {
      st |= kReadSeqGap;
      ++counters_.seq_gaps;
    }
    last_seq_ = out.seq;
    last_new_us_ = now_us;
  } else if (last_new_us_ >= 0 && now_us - last_new_us_ > limits_.stale_after_us) {
    st |= kReadStale;
    ++counters_.stale;
  }
  st |= checker_.check(out) | skipped;
  sync_counts();
  return st;
}

bool Hal::write(const Vec6& volts) {
  ++counters_.writes;
  Vec6 v = volts;
  bool clamped = false, refused = false;
  for (int i = 0; i < kNumDrives; ++i) {
    if (!std::isfinite(v[i])) {
      v[i] = 0.0;
      refused = true;
    } else if (std::abs(v[i]) > limits_.voltage) {
      v[i] = std::copysign(limits_.voltage, v[i]);
      clamped = true;
    }
  }
  if (refused) ++counters_.write_refused;
  if (clamped) ++counters_.write_clamped;
  if (state_ != HalState::Active && state_ != HalState::Error) {
    driver_faults_ |= kDriverLifecycle;
    ++counters_.write_failed;
    return false;
  }
  // The time of the command: the read that started this tick (a write follows its read).
  const std::int64_t now_us = last_read_us_ < 0 ? 0 : last_read_us_;
  const double period = last_write_us_ < 0 ? limits_.min_frame_interval : 1e-6 * static_cast<double>(now_us - last_write_us_);
  last_write_us_ = now_us;
  const ReturnType r = backend_->write(now_us, period, v);
  if (r != ReturnType::Ok) {   // this command did not go out: FAULT_HAL_WRITE in the loop
    ++counters_.write_failed;
    return false;
  }
  return true;
}

}  // namespace coman::hal
