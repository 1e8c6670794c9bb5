// rt_runner's paced loop on its own clock, with the plain and the hybrid (sleep, then spin)
// wait: the wait never returns before its deadline, every paced tick after the first is
// counted against a deadline, and the loop allocates nothing.  No timed assertion: only what
// holds however loaded the machine is.
#include <gtest/gtest.h>

#include <atomic>

#include "alloc_counter.hpp"
#include "daemon_rig.hpp"
#include "rt_runner.hpp"

using namespace coman;
using namespace coman::daemon;

// Deadlines in the past, now, and ahead by less or more than the spin margin.
TEST(RtRunner, WaitUntilNeverReturnsBeforeTheDeadline) {
  for (const std::int64_t spin_ns : {0LL, 50000LL, 300000LL})
    for (const std::int64_t ahead_ns : {-100000LL, 0LL, 20000LL, 100000LL, 500000LL}) {
      const std::int64_t deadline = monotonic_ns() + ahead_ns;
      wait_until(deadline, spin_ns);
      EXPECT_GE(monotonic_ns(), deadline) << "spin " << spin_ns << " ns, deadline " << ahead_ns << " ns ahead";
    }
}

namespace {
struct PacedRun {
  RunResult rr;
  long allocations = 0;
  std::vector<std::int64_t> stamps;   // the tick records' utime, us
};

PacedRun paced_run(int spin_us) {
  coman::test::Rig r("B", [&](DaemonConfig& c) {
    c.rate_hz = 1000;
    c.duration = 0.05;   // 50 ticks, then the ramp to 0 V
    c.wakeup_spin_us = spin_us;
  });
  r.loop->set_mode_local(Mode::Hold, 0);
  const std::atomic<bool> stop{false};
  PacedRun out;
  {
    coman::test::AllocCounter c;
    out.rr = run_loop(*r.loop, *r.q, r.cfg, /*paced=*/true, stop);
    out.allocations = c.count();
  }
  TickRecord t;
  while (r.q->ticks.pop(t)) out.stamps.push_back(t.utime);
  EXPECT_EQ(r.q->dropped_records.load(), 0);
  return out;
}
}  // namespace

class PacedLoop : public ::testing::TestWithParam<int> {};

TEST_P(PacedLoop, TicksEveryDeadlineCountsItsWakeUpAndDoesNotAllocate) {
  const PacedRun p = paced_run(GetParam());
  EXPECT_EQ(p.allocations, 0);
  // The configured ticks, then the ramp to 0 V.
  EXPECT_GE(p.rr.ticks, 50);
  EXPECT_EQ(static_cast<std::int64_t>(p.stamps.size()), p.rr.ticks);
  // Every tick but the first (which has no deadline) is counted against the deadline it
  // waited for.
  EXPECT_EQ(p.rr.wakeup.count(), p.rr.ticks - 1);
  // Ticks start on the wall clock, in order (a paced tick's stamp is its start).
  for (std::size_t k = 1; k < p.stamps.size(); ++k) EXPECT_GE(p.stamps[k], p.stamps[k - 1]) << "tick " << k;
  EXPECT_GT(p.rr.loop_cpu_ns, 0);
}

INSTANTIATE_TEST_SUITE_P(Waits, PacedLoop, ::testing::Values(0, 300),
                         [](const auto& info) { return info.param ? "SleepThenSpin300us" : "Sleep"; });
