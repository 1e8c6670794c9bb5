// The loop side of a driver that runs on another thread: the driver thread (the daemon's
// LCM robot bridge, cpp/daemon/lcm_robot_bridge.hpp, or an EtherCAT / UDP driver) writes
// complete, calibrated frames into `sensors` and sends what arrives in `commands`.  This
// backend only touches the two lock-free structures, so the real-time loop does no I/O of
// its own.  Staleness and sequence gaps
// are detected by the Hal wrapper (hal.hpp) from the frames' seq.  Every frame that
// arrives is checked (check_skipped), not only the newest: a single bad frame followed by
// a good one within one tick still trips the fault.
#pragma once

#include <linux/futex.h>
#include <sys/syscall.h>
#include <unistd.h>

#include <cerrno>
#include <ctime>

#include "coman/hal/hal.hpp"
#include "coman/hal/lockfree.hpp"

namespace coman::hal {

struct RobotCommand {
  std::int64_t seq = 0;
  std::int64_t sensor_seq = 0;
  Vec6 volts = Vec6::Zero();
};

// Every frame the bridge decodes, in arrival order, bounded.  A frame that does not fit
// is dropped and counted; the loop sees the gap in seq.
// The writer also bumps an arrival counter and wakes a loop waiting for it (a futex: no
// lock, one system call per frame on each side only when someone waits).
class SensorMailbox {
 public:
  void write(const SensorFrame& f) {
    if (!frames_.push(f)) dropped_.fetch_add(1, std::memory_order_relaxed);
    arrivals_.fetch_add(1, std::memory_order_release);
    futex(FUTEX_WAKE_PRIVATE, INT32_MAX, nullptr);
  }
  bool pop(SensorFrame& f) { return frames_.pop(f); }
  std::int64_t dropped() const { return dropped_.load(std::memory_order_relaxed); }
  std::uint32_t arrivals() const { return arrivals_.load(std::memory_order_acquire); }
  // Blocks until arrivals() differs from `seen` or CLOCK_MONOTONIC reaches deadline_ns;
  // true when a frame arrived.
  bool wait(std::uint32_t seen, std::int64_t deadline_ns) const {
    timespec ts{static_cast<time_t>(deadline_ns / 1000000000LL), static_cast<long>(deadline_ns % 1000000000LL)};
    while (arrivals() == seen) {
      const long r = futex(FUTEX_WAIT_BITSET_PRIVATE, static_cast<int>(seen), &ts, FUTEX_BITSET_MATCH_ANY);
      if (r != 0 && errno == ETIMEDOUT) return arrivals() != seen;
    }
    return true;
  }

 private:
  long futex(int op, int val, const timespec* ts, int bitset = 0) const {
    return syscall(SYS_futex, reinterpret_cast<const std::uint32_t*>(&arrivals_), op, val, ts, nullptr, bitset);
  }
  SpscQueue<SensorFrame, 64> frames_;
  std::atomic<std::int64_t> dropped_{0};
  alignas(64) std::atomic<std::uint32_t> arrivals_{0};
  static_assert(sizeof(std::atomic<std::uint32_t>) == sizeof(std::uint32_t), "futex word");
};
using CommandQueue = SpscQueue<RobotCommand, 64>;

class RobotBackend : public Backend {
 public:
  RobotBackend(SensorMailbox& sensors, CommandQueue& commands)
      : sensors_(sensors), commands_(commands) {}
  const char* name() const override { return "robot"; }
  // Takes every frame queued since the last tick; all but the newest through `check`.
  std::uint8_t check_skipped(FrameChecker& check) override {
    seen_ = sensors_.arrivals();   // before popping: a frame after this wakes the next wait
    std::uint8_t st = 0;
    while (sensors_.pop(incoming_)) {
      if (have_pending_) st |= check.check(pending_);
      pending_ = incoming_;
      have_pending_ = true;
    }
    return st;
  }
  // The newest frame (check_skipped, which the Hal calls first, took it off the queue).
  ReturnType read(std::int64_t, double, SensorFrame& out) override {
    if (have_pending_) {
      last_ = pending_;
      have_pending_ = false;
      have_last_ = true;
    }
    if (!have_last_) return ReturnType::NoData;
    out = last_;
    return ReturnType::Ok;
  }
  ReturnType write(std::int64_t, double, const Vec6& volts) override {
    RobotCommand c;
    c.seq = ++seq_;
    c.sensor_seq = last_.seq;
    c.volts = volts;
    const bool ok = commands_.push(c);   // full queue: the I/O thread is not keeping up
    if (on_command_) on_command_(on_command_arg_);   // wake the I/O thread to send it now
    return ok ? ReturnType::Ok : ReturnType::Error;
  }
  bool wait_for_frame(std::int64_t deadline_ns) override { return sensors_.wait(seen_, deadline_ns); }
  // Called after every command is queued (the I/O thread's wake-up); set before the loop runs.
  void set_command_callback(void (*f)(void*), void* arg) {
    on_command_ = f;
    on_command_arg_ = arg;
  }

 private:
  SensorMailbox& sensors_;
  CommandQueue& commands_;
  SensorFrame last_, pending_, incoming_;
  bool have_last_ = false, have_pending_ = false;
  std::int64_t seq_ = 0;
  std::uint32_t seen_ = 0;
  void (*on_command_)(void*) = nullptr;
  void* on_command_arg_ = nullptr;
};

}  // namespace coman::hal
