#include "coman/hal/hal.hpp"

#include <cmath>

namespace coman::hal {

Hal::Hal(std::unique_ptr<Backend> backend, const HalLimits& limits)
    : backend_(std::move(backend)), limits_(limits) {}

std::uint8_t Hal::read(SensorFrame& out, std::int64_t now_us) {
  ++counters_.reads;
  if (!backend_->read(out)) {
    ++counters_.no_data;
    return kReadNoData;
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
  if (!out.all_finite()) {
    st |= kReadNonFinite;
    ++counters_.nonfinite;
  } else if (out.q.cwiseAbs().maxCoeff() > limits_.max_abs_angle ||
             out.theta.cwiseAbs().maxCoeff() > limits_.max_abs_angle ||
             out.qdot.cwiseAbs().maxCoeff() > limits_.max_link_velocity) {
    st |= kReadOutOfRange;
    ++counters_.out_of_range;
  }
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
