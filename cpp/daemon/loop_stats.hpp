// Timing statistics of the loop over a status interval: fixed histograms (1 us bins up
// to 20 ms, an overflow count), so recording and the percentiles allocate nothing.
#pragma once

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>

namespace coman::daemon {

class Histogram {
 public:
  static constexpr int kBins = 20000;   // 1 us each, then one overflow bin
  void add(double us) {
    ++n_;
    max_ = std::max(max_, us);
    const int b = std::clamp(static_cast<int>(us), 0, kBins);
    if (b == kBins) {   // kept out of the used range: one stall must not widen every scan
      ++overflow_;
      return;
    }
    ++bins_[b];
    lo_ = std::min(lo_, b);
    hi_ = std::max(hi_, b);
  }
  // Upper edge of the bin holding the q-quantile (us); 0 when empty.
  double quantile(double q) const {
    if (n_ == 0) return 0.0;
    const int b = quantile_bin(q);
    return b <= kBins ? std::min(static_cast<double>(b + 1), max_) : max_;
  }
  // Lower edge of that bin: the q-quantile of the samples rounded down to whole us, as
  // cyclictest's histogram counts its latencies (bench/run_daemon_timing compares the two).
  double quantile_floor(double q) const {
    if (n_ == 0) return 0.0;
    const int b = quantile_bin(q);
    return b < kBins ? static_cast<double>(b) : std::floor(max_);
  }
  double max() const { return max_; }
  std::int64_t count() const { return n_; }
  // Zeroes only the bins between the lowest and highest used: a status interval's samples
  // sit in a few hundred bins, and clearing all 80 kB at every status period was a
  // multi-microsecond stall of the loop.
  void clear() {
    if (hi_ >= lo_) std::fill(bins_.begin() + lo_, bins_.begin() + hi_ + 1, 0);
    n_ = 0;
    overflow_ = 0;
    max_ = 0.0;
    lo_ = kBins;
    hi_ = -1;
  }

 private:
  // The bin holding the q-quantile: a regular bin, kBins when it falls in the overflow,
  // kBins + 1 when the counts do not reach it (the largest sample then stands for it).
  int quantile_bin(double q) const {
    const std::int64_t target = static_cast<std::int64_t>(std::ceil(q * static_cast<double>(n_)));
    std::int64_t acc = 0;
    for (int b = lo_; b <= hi_; ++b) {
      acc += bins_[b];
      if (acc >= target) return b;
    }
    return overflow_ > 0 && acc + overflow_ >= target ? kBins : kBins + 1;
  }

  std::array<std::int32_t, kBins> bins_{};
  std::int64_t n_ = 0, overflow_ = 0;
  double max_ = 0.0;
  int lo_ = kBins, hi_ = -1;   // range of the regular bins used since the last clear
};

struct LoopStats {
  Histogram period, jitter, compute;
  std::int64_t misses = 0, ticks = 0;
  void clear_interval() {
    period.clear();
    jitter.clear();
    compute.clear();
  }
};

}  // namespace coman::daemon
