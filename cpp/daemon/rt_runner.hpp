// Runs the control loop at a fixed rate on absolute deadlines (clock_nanosleep with
// TIMER_ABSTIME): overruns are counted and the schedule skips ahead; or, robot-paced, on
// the arrival of each sensor frame.  Unpaced (the
// simulator in lockstep with --realtime off) it runs as fast as the I/O thread keeps up,
// with simulated time.  Real-time set-up (SCHED_FIFO, mlockall, stack prefault, CPU
// affinity, 1 ns timer slack) is tried and reported; it never silently fails.  On its own
// clock the loop can spin the last realtime.wakeup_spin_us before each deadline instead of
// sleeping them (a busy core is not woken from idle); each tick's wake-up latency, the time
// its body starts minus its deadline, is counted in RunResult::wakeup.
#pragma once

#include <atomic>
#include <string>

#include "control_loop.hpp"
#include "loop_stats.hpp"

namespace coman::daemon {

// What setup_thread achieved for the calling thread (memory locking is process-wide:
// lock_memory, checked separately by the caller).
struct RtSetup {
  bool fifo = false, affinity = false, prefault = false, slack = false;
  std::string problems;   // one line per thing that could not be done
  bool complete() const { return fifo; }
};

// Process-wide: mlockall(MCL_CURRENT | MCL_FUTURE).
bool lock_memory(std::string& why);

// The kernel's PM QoS CPU latency request (/dev/cpu_dma_latency): while an object holds it,
// idle cores wake within `us` microseconds (0: no deep idle states; what cyclictest asks by
// default, so a loop without it measures the idle exit on top of the scheduler's latency).
class CpuLatencyRequest {
 public:
  CpuLatencyRequest() = default;
  ~CpuLatencyRequest();
  CpuLatencyRequest(const CpuLatencyRequest&) = delete;
  CpuLatencyRequest& operator=(const CpuLatencyRequest&) = delete;
  // False with `why` when the request could not be made (no device, no permission).
  bool hold(int us, std::string& why);
  bool held() const { return fd_ >= 0; }

 private:
  int fd_ = -1;
};
// Calling thread: SCHED_FIFO at `priority`, affinity to `cpu` (-1: none), stack prefault,
// timer slack 1 ns (the kernel gives SCHED_FIFO threads none anyway; without SCHED_FIFO the
// default 50 us of slack would be added to every wake-up).
RtSetup setup_thread(int priority, int cpu);

// CLOCK_MONOTONIC, ns: the clock of the loop's deadlines.
std::int64_t monotonic_ns();
// Returns at `deadline` (monotonic_ns) or later, never earlier: sleeps to it with
// clock_nanosleep(TIMER_ABSTIME), or with spin_ns > 0 sleeps to spin_ns before it and spins
// on the clock for the rest (the realtime.wakeup_spin_us hybrid wait).  Real-time safe.
void wait_until(std::int64_t deadline, std::int64_t spin_ns);

struct RunResult {
  std::int64_t ticks = 0;
  std::int64_t misses = 0;
  // Paced on the loop's own clock: each tick's start minus its absolute deadline, us (the
  // first tick, which has none, and robot-paced ticks are not counted).
  Histogram wakeup;
  std::int64_t loop_cpu_ns = 0;   // CPU time of the loop's thread over the run (the spin's cost)
};

// How ticks are started.
enum class Pacing {
  Own,        // the loop's clock (paced) or as fast as the I/O thread keeps up (unpaced)
  Frames,     // robot-paced: each tick starts when the HAL's next frame arrives, or 1.5
              // periods after the last tick started (a missed deadline)
  Lockstep,   // each tick waits for the HAL's next frame however long it takes (no deadline,
              // simulated time): one tick, one command, per frame.  After
              // robot_hal.lockstep_timeout of wall clock without one (0.2 s once stopping) the
              // robot is gone: DRIVER_ROBOT_SILENT, and the ticks run on without waiting
};

// stop: set by the signal handler; the loop then ramps the voltages to zero and returns.
// frames: the HAL whose frames pace the loop (Frames, Lockstep); null for Own.
RunResult run_loop(ControlLoop& loop, Queues& q, const DaemonConfig& cfg, bool paced,
                   const std::atomic<bool>& stop, hal::Hal* frames = nullptr, Pacing pacing = Pacing::Frames);

}  // namespace coman::daemon
