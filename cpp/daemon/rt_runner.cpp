#include "rt_runner.hpp"

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <ctime>
#include <fcntl.h>
#include <pthread.h>
#include <sched.h>
#include <sys/mman.h>
#include <sys/prctl.h>
#include <thread>
#include <unistd.h>

namespace coman::daemon {

namespace {
std::int64_t mono_ns() {
  timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<std::int64_t>(ts.tv_sec) * 1000000000LL + ts.tv_nsec;
}
timespec to_ts(std::int64_t ns) {
  timespec ts;
  ts.tv_sec = static_cast<time_t>(ns / 1000000000LL);
  ts.tv_nsec = static_cast<long>(ns % 1000000000LL);
  return ts;
}
std::int64_t thread_cpu_ns() {
  timespec ts;
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return static_cast<std::int64_t>(ts.tv_sec) * 1000000000LL + ts.tv_nsec;
}
inline void cpu_relax() {
#if defined(__x86_64__) || defined(__i386__)
  __builtin_ia32_pause();
#elif defined(__aarch64__)
  asm volatile("yield");
#endif
}
}  // namespace

std::int64_t monotonic_ns() { return mono_ns(); }

void wait_until(std::int64_t deadline, std::int64_t spin_ns) {
  const timespec ts = to_ts(deadline - spin_ns);
  while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, nullptr) == EINTR) {
  }
  if (spin_ns > 0)
    while (mono_ns() < deadline) cpu_relax();
}

bool lock_memory(std::string& why) {
  if (mlockall(MCL_CURRENT | MCL_FUTURE) != 0) {
    why = std::string("mlockall: ") + std::strerror(errno);
    return false;
  }
  return true;
}

CpuLatencyRequest::~CpuLatencyRequest() {
  if (fd_ >= 0) close(fd_);   // closing the device ends the request
}

bool CpuLatencyRequest::hold(int us, std::string& why) {
  const int fd = open("/dev/cpu_dma_latency", O_WRONLY | O_CLOEXEC);
  if (fd < 0) {
    why = std::string("/dev/cpu_dma_latency: ") + std::strerror(errno);
    return false;
  }
  const std::int32_t v = us;   // the device takes a binary 32-bit value
  if (write(fd, &v, sizeof v) != static_cast<ssize_t>(sizeof v)) {
    why = std::string("/dev/cpu_dma_latency: write: ") + std::strerror(errno);
    close(fd);
    return false;
  }
  if (fd_ >= 0) close(fd_);
  fd_ = fd;
  return true;
}

RtSetup setup_thread(int priority, int cpu) {
  RtSetup r;
  sched_param sp{};
  sp.sched_priority = priority;
  const int e = pthread_setschedparam(pthread_self(), SCHED_FIFO, &sp);
  if (e == 0) r.fifo = true;
  else r.problems += std::string("SCHED_FIFO priority ") + std::to_string(priority) + ": " + std::strerror(e) + "\n";
  if (cpu >= 0) {
    cpu_set_t set;
    CPU_ZERO(&set);
    CPU_SET(cpu, &set);
    const int a = pthread_setaffinity_np(pthread_self(), sizeof(set), &set);
    if (a == 0) r.affinity = true;
    else r.problems += "CPU affinity " + std::to_string(cpu) + ": " + std::strerror(a) + "\n";
  }
  if (prctl(PR_SET_TIMERSLACK, 1UL, 0UL, 0UL, 0UL) == 0) r.slack = true;
  else r.problems += std::string("timer slack 1 ns: ") + std::strerror(errno) + "\n";
  // Touch the stack the loop will use so its pages are resident before the first tick.
  volatile unsigned char stack[256 * 1024];
  for (std::size_t i = 0; i < sizeof(stack); i += 4096) stack[i] = 0;
  r.prefault = true;
  return r;
}

namespace {
// Lockstep: blocks until the HAL's next frame.  False when the robot is gone: no frame for
// cfg.lockstep_timeout, or for 0.2 s once the run is stopping (SIGTERM must end the run
// even without a robot).
bool wait_lockstep(hal::Hal& hal, const DaemonConfig& cfg, const std::atomic<bool>& stop) {
  const std::int64_t t0 = mono_ns();
  const std::int64_t give_up = t0 + static_cast<std::int64_t>(cfg.lockstep_timeout * 1e9);
  std::int64_t stopping_since = -1;
  for (;;) {
    const std::int64_t now = mono_ns();
    if (stop.load(std::memory_order_relaxed) && stopping_since < 0) stopping_since = now;
    const std::int64_t until = stopping_since >= 0 ? stopping_since + 200000000LL : give_up;
    if (now >= until) return false;
    // Slices of 50 ms, so a stop request is seen while waiting.
    if (hal.wait_for_frame(std::min<std::int64_t>(until, now + 50000000LL))) return true;
  }
}
}  // namespace

RunResult run_loop(ControlLoop& loop, Queues& q, const DaemonConfig& cfg, bool paced,
                   const std::atomic<bool>& stop, hal::Hal* frames, Pacing pacing) {
  if (!frames) pacing = Pacing::Own;
  bool robot_gone = false;   // lockstep: the robot stopped answering
  const std::int64_t period_ns = static_cast<std::int64_t>(1e9 / cfg.rate_hz + 0.5);
  const std::int64_t max_ticks =
      cfg.duration > 0 ? static_cast<std::int64_t>(cfg.duration * cfg.rate_hz + 0.5) : -1;
  // Robot-paced: a tick starts when the robot's next frame arrives, or half a period after
  // it was due (the tick then runs on the old frame and the staleness check counts on).
  const std::int64_t frame_wait_ns = period_ns + period_ns / 2;
  const std::int64_t spin_ns = 1000LL * cfg.wakeup_spin_us;
  RunResult rr;
  const std::int64_t cpu0 = thread_cpu_ns();
  // Tick 0 runs at once (its deadline is now), tick k is due k periods later.  (It was once
  // set a period ahead, which made the first period two.)
  std::int64_t next = mono_ns();
  std::int64_t deadline = -1;   // the one the loop last slept to (-1: none, tick 0)
  std::int64_t prev_start = -1;
  bool shutdown = false;
  std::int64_t tick = 0;
  for (;;) {
    if (!shutdown && (stop.load(std::memory_order_relaxed) || (max_ticks >= 0 && tick >= max_ticks) ||
                      loop.fatal_error())) {
      loop.request_shutdown();
      shutdown = true;
    }
    if (shutdown && loop.finished()) break;
    if (!paced) {
      // As fast as possible, but never faster than the I/O thread drains the records.
      while (q.ticks.size() > q.ticks.capacity() / 2 || q.status.size() > q.status.capacity() / 2 ||
             q.acks.size() > q.acks.capacity() / 2)
        std::this_thread::sleep_for(std::chrono::microseconds(200));
    }
    if (pacing == Pacing::Lockstep && !robot_gone && !wait_lockstep(*frames, cfg, stop)) {
      robot_gone = true;
      frames->robot_silent();
    }
    const std::int64_t t0 = mono_ns();
    if (deadline >= 0) rr.wakeup.add(1e-3 * static_cast<double>(t0 - deadline));
    const std::int64_t now_us = paced ? t0 / 1000 : tick * period_ns / 1000;
    loop.tick(now_us);
    ++tick;
    const std::int64_t t1 = mono_ns();
    const double period_us = prev_start < 0 ? 1e6 / cfg.rate_hz : 1e-3 * static_cast<double>(t0 - prev_start);
    prev_start = t0;
    const double compute_us = 1e-3 * static_cast<double>(t1 - t0);
    if (pacing == Pacing::Frames) {
      std::int64_t missed = 0;
      if (!frames->wait_for_frame(t0 + frame_wait_ns)) {
        missed = 1;   // the robot's frame was late by more than half a period
        rr.misses += 1;
      }
      loop.record_timing(period_us, compute_us, missed);
    } else if (paced) {
      next += period_ns;
      const std::int64_t after = mono_ns();
      std::int64_t missed = 0;
      if (after > next) {   // overrun: count and skip the deadlines already passed
        missed = (after - next) / period_ns + 1;
        rr.misses += missed;
        next += missed * period_ns;
      }
      // Recorded before the wait, so that the wake-up runs straight into the next tick.
      loop.record_timing(period_us, compute_us, missed);
      wait_until(next, spin_ns);
      deadline = next;
    } else {
      loop.record_timing(1e6 / cfg.rate_hz, compute_us, 0);
    }
  }
  rr.ticks = tick;
  rr.loop_cpu_ns = thread_cpu_ns() - cpu0;
  return rr;
}

}  // namespace coman::daemon
