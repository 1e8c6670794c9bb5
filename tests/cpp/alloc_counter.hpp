// Counts heap allocations: replaces global operator new/delete for the test binary that
// includes it (include from exactly one translation unit).
#pragma once

#include <atomic>
#include <cstdlib>
#include <new>

namespace coman::test {
inline std::atomic<long> g_allocs{0};
inline std::atomic<bool> g_counting{false};

class AllocCounter {
 public:
  AllocCounter() {
    g_allocs = 0;
    g_counting = true;
  }
  ~AllocCounter() { g_counting = false; }
  long count() const { return g_allocs.load(); }
};
}  // namespace coman::test

// GCC cannot see that these replacements pair malloc with free on purpose.
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wmismatched-new-delete"
void* operator new(std::size_t n) {
  if (coman::test::g_counting.load(std::memory_order_relaxed)) coman::test::g_allocs.fetch_add(1);
  if (void* p = std::malloc(n ? n : 1)) return p;
  throw std::bad_alloc();
}
void operator delete(void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }
#pragma GCC diagnostic pop
