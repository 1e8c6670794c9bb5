// Bounded lock-free primitives between the real-time loop and the I/O thread.
// Single producer, single consumer; no allocation after construction; no locks.
#pragma once

#include <array>
#include <atomic>
#include <cstddef>
#include <cstdint>

namespace coman::hal {

// Ring buffer of N-1 usable slots (N a power of two).  push() fails (returns false) when
// full rather than blocking: the real-time side counts the drop and moves on.
template <class T, std::size_t N>
class SpscQueue {
  static_assert((N & (N - 1)) == 0 && N >= 2, "capacity must be a power of two");

 public:
  bool push(const T& v) {
    const std::size_t h = head_.load(std::memory_order_relaxed);
    const std::size_t next = (h + 1) & (N - 1);
    if (next == tail_.load(std::memory_order_acquire)) return false;
    buf_[h] = v;
    head_.store(next, std::memory_order_release);
    return true;
  }
  bool pop(T& out) {
    const std::size_t t = tail_.load(std::memory_order_relaxed);
    if (t == head_.load(std::memory_order_acquire)) return false;
    out = buf_[t];
    tail_.store((t + 1) & (N - 1), std::memory_order_release);
    return true;
  }
  bool empty() const {
    return tail_.load(std::memory_order_acquire) == head_.load(std::memory_order_acquire);
  }
  // Approximate number of queued items (exact for the producer or the consumer thread).
  std::size_t size() const {
    return (head_.load(std::memory_order_acquire) - tail_.load(std::memory_order_acquire)) & (N - 1);
  }
  static constexpr std::size_t capacity() { return N - 1; }

 private:
  std::array<T, N> buf_{};
  alignas(64) std::atomic<std::size_t> head_{0};
  alignas(64) std::atomic<std::size_t> tail_{0};
};

// Latest-value mailbox (triple buffer): the writer never waits, the reader always gets the
// newest complete value, no torn reads and no data race.
template <class T>
class LatestValue {
 public:
  void write(const T& v) {
    buf_[back_] = v;
    // publish back as the middle buffer, mark it fresh; take the old middle as new back
    const std::uint8_t old = middle_.exchange(static_cast<std::uint8_t>(back_ | kFresh),
                                              std::memory_order_acq_rel);
    back_ = old & kIndex;
  }
  // True when a value newer than the last read was taken.
  bool read(T& out) {
    if (middle_.load(std::memory_order_acquire) & kFresh) {
      const std::uint8_t old = middle_.exchange(front_, std::memory_order_acq_rel);
      front_ = old & kIndex;
      out = buf_[front_];
      has_ = true;
      return true;
    }
    if (has_) out = buf_[front_];
    return false;
  }
  bool has_value() const { return has_; }

 private:
  static constexpr std::uint8_t kFresh = 4, kIndex = 3;
  std::array<T, 3> buf_{};
  std::uint8_t back_ = 0, front_ = 1;     // owned by writer / reader
  std::atomic<std::uint8_t> middle_{2};
  bool has_ = false;
};

}  // namespace coman::hal
