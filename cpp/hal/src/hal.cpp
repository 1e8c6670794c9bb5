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

Hal::Hal(std::unique_ptr<Backend> backend, const HalLimits& limits)
    : backend_(std::move(backend)), limits_(limits), checker_(limits_) {}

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
  // Frames older than the newest, each through the same checks (a robot driver may have
  // delivered several since the last tick).
  std::uint8_t skipped = backend_->check_skipped(checker_);
  if (!backend_->read(out)) {
    ++counters_.no_data;
    sync_counts();
    return kReadNoData | skipped;
  }
  if (out.utime == 0) out.utime = now_us;
  std::uint8_t st = kReadOk;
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
  if (!backend_->write(v)) {
    ++counters_.write_failed;
    return false;
  }
  return true;
}

}  // namespace coman::hal
