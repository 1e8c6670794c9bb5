// A bounded lock-free ring of variable-length byte records, single producer (the I/O
// thread) and single consumer (the log writer thread).  Log events range from a few bytes
// of inbound garbage to whole joint states, so fixed slots (hal::SpscQueue) would either
// waste memory or refuse large events; here a record takes its length plus 4 bytes.
// The storage is allocated once, in the constructor; push() never blocks or allocates and
// returns false when the record does not fit (the caller counts the drop).
#pragma once

#include <atomic>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <memory>
#include <vector>

namespace coman::daemon {

class LogRing {
 public:
  // capacity: bytes, rounded up to a power of two (at least 64).
  explicit LogRing(std::size_t capacity) {
    std::size_t c = 64;
    while (c < capacity) c <<= 1;
    cap_ = c;
    buf_ = std::make_unique<unsigned char[]>(cap_);
    std::memset(buf_.get(), 0, cap_);   // touch every page now, not on the first push
  }

  std::size_t capacity() const { return cap_; }
  // The largest record push() can ever take.
  std::size_t max_record() const { return cap_ - kLen; }

  // Producer: one record made of up to three parts (header, channel, data).
  bool push(const void* a, std::size_t na, const void* b, std::size_t nb, const void* c, std::size_t nc) {
    const std::size_t n = na + nb + nc;
    if (n > max_record()) return false;
    const std::uint64_t h = head_.load(std::memory_order_relaxed);
    const std::uint64_t t = tail_.load(std::memory_order_acquire);
    if (cap_ - (h - t) < n + kLen) return false;
    const std::uint32_t len = static_cast<std::uint32_t>(n);
    std::uint64_t p = h;
    put(p, &len, kLen);
    put(p, a, na);
    put(p, b, nb);
    put(p, c, nc);
    head_.store(p, std::memory_order_release);
    return true;
  }

  // Consumer: the next record into `out` (resized; the consumer thread may allocate).
  bool pop(std::vector<unsigned char>& out) {
    const std::uint64_t t = tail_.load(std::memory_order_relaxed);
    if (t == head_.load(std::memory_order_acquire)) return false;
    std::uint32_t len = 0;
    std::uint64_t p = t;
    get(p, &len, kLen);
    out.resize(len);
    get(p, out.data(), len);
    tail_.store(p, std::memory_order_release);
    return true;
  }

  bool empty() const { return tail_.load(std::memory_order_acquire) == head_.load(std::memory_order_acquire); }

 private:
  static constexpr std::size_t kLen = sizeof(std::uint32_t);

  void put(std::uint64_t& pos, const void* src, std::size_t n) {
    if (n == 0) return;
    const std::size_t off = static_cast<std::size_t>(pos & (cap_ - 1));
    const std::size_t first = n < cap_ - off ? n : cap_ - off;   // up to the end, then wrap
    std::memcpy(buf_.get() + off, src, first);
    std::memcpy(buf_.get(), static_cast<const unsigned char*>(src) + first, n - first);
    pos += n;
  }
  void get(std::uint64_t& pos, void* dst, std::size_t n) const {
    if (n == 0) return;
    const std::size_t off = static_cast<std::size_t>(pos & (cap_ - 1));
    const std::size_t first = n < cap_ - off ? n : cap_ - off;
    std::memcpy(dst, buf_.get() + off, first);
    std::memcpy(static_cast<unsigned char*>(dst) + first, buf_.get(), n - first);
    pos += n;
  }

  std::size_t cap_ = 0;
  std::unique_ptr<unsigned char[]> buf_;
  // Byte positions since start (64 bits: they never wrap); the index is pos & (cap_ - 1).
  alignas(64) std::atomic<std::uint64_t> head_{0};
  alignas(64) std::atomic<std::uint64_t> tail_{0};
};

}  // namespace coman::daemon
