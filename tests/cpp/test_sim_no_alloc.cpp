// Plant::step() (and what a real-time loop calls around it: sensors(), truth(), a policy,
// save/restore, set_phase) must not touch the heap.  Global operator new is replaced and,
// on glibc, the malloc family wrapped (Eigen's dynamic storage calls malloc directly).
#include <gtest/gtest.h>

#include <atomic>
#include <cerrno>
#include <cstdlib>
#include <new>

#include "sim_test_support.hpp"

namespace {
std::atomic<long> g_allocs{0};
std::atomic<bool> g_counting{false};
inline void note_alloc() {
  if (g_counting.load(std::memory_order_relaxed)) g_allocs.fetch_add(1, std::memory_order_relaxed);
}
}  // namespace

#if defined(__GLIBC__)
#define COMAN_TEST_COUNT_MALLOC 1
extern "C" {
void* __libc_malloc(std::size_t);
void* __libc_calloc(std::size_t, std::size_t);
void* __libc_realloc(void*, std::size_t);
void* __libc_memalign(std::size_t, std::size_t);
void* malloc(std::size_t n) noexcept {
  note_alloc();
  return __libc_malloc(n);
}
void* calloc(std::size_t k, std::size_t n) noexcept {
  note_alloc();
  return __libc_calloc(k, n);
}
void* realloc(void* p, std::size_t n) noexcept {
  note_alloc();
  return __libc_realloc(p, n);
}
void* aligned_alloc(std::size_t a, std::size_t n) noexcept {
  note_alloc();
  return __libc_memalign(a, n);
}
int posix_memalign(void** out, std::size_t a, std::size_t n) noexcept {
  note_alloc();
  void* p = __libc_memalign(a, n);
  if (!p) return ENOMEM;
  *out = p;
  return 0;
}
}
#else
#define COMAN_TEST_COUNT_MALLOC 0
#endif

__attribute__((noinline)) void* operator new(std::size_t n) {
  if (!COMAN_TEST_COUNT_MALLOC) note_alloc();
  if (void* p = std::malloc(n ? n : 1)) return p;
  throw std::bad_alloc();
}
__attribute__((noinline)) void operator delete(void* p) noexcept { std::free(p); }
__attribute__((noinline)) void operator delete(void* p, std::size_t) noexcept { std::free(p); }

using namespace coman;
using namespace coman::sim;

namespace {

class AllocCounter {
 public:
  AllocCounter() {
    g_allocs = 0;
    g_counting = true;
  }
  ~AllocCounter() { g_counting = false; }
  long stop() {
    g_counting = false;
    return g_allocs.load();
  }
};

__attribute__((noinline)) void allocate_something() {
  auto* v = new std::vector<double>(100);
  delete v;
}

TEST(SimNoAllocation, CounterSeesAnAllocation) {
  AllocCounter c;
  allocate_something();
  EXPECT_GE(c.stop(), 1);
}

TEST(SimNoAllocation, StepAndTheCallsAroundIt) {
  auto models = coman::test::stock_models();
  for (PlantKind k : {PlantKind::Reduced, PlantKind::Contact}) {
    for (Integrator integ : {Integrator::Default, Integrator::RK4}) {
      PlantOptions o;
      o.integrator = integ;
      o.sensors.noise = true;
      o.sensors.quantise = true;
      o.sensors.delay_one_tick = true;
      auto p = make_plant(k, models, o);
      BaselineMotorPd pd(models);
      pd.add_setpoint(0.05, coman::test::fig2_setpoint());
      Push push;
      push.magnitude = 10.0;
      push.start = 0.02;
      push.duration = 0.05;
      p->add_push(push);
      Vec6 V;
      double sink = 0.0;
      PlantState saved;
      AllocCounter c;
      for (int i = 0; i < 100; ++i) {
        pd.compute(p->sensors(), p->time(), V);
        p->step(V);
        sink += p->sensors().ft_left[2] + p->truth().cop_x + p->energy();
        if (i == 30) saved = p->save();
        if (k == PlantKind::Reduced && i == 40) p->set_phase(Phase::LSS);
        if (k == PlantKind::Reduced && i == 60) p->set_phase(Phase::DS);
        if (i == 70) p->perturb_velocity(Vec6::Constant(0.01));
      }
      p->restore(saved);
      p->step(V);
      const long n = c.stop();
      EXPECT_EQ(n, 0) << plant_kind_name(k) << " " << integrator_name(integ);
      EXPECT_TRUE(std::isfinite(sink));
    }
  }
}

}  // namespace
