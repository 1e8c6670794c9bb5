// Counts heap allocations: replaces global operator new/delete and, on glibc, wraps the
// malloc family (Eigen's dynamic storage calls malloc directly), for the test binary that
// includes it (include from exactly one translation unit).  Under AddressSanitizer the
// allocator is ASan's: wrapping it would hand ASan blocks it never allocated (the test
// binary crashes at start), so there the count comes from ASan's own malloc hook, which
// sees every malloc and every operator new.
#pragma once

#include <atomic>
#include <cerrno>
#include <cstdlib>
#include <new>

namespace coman::test {
inline std::atomic<long> g_allocs{0};
inline std::atomic<bool> g_counting{false};
inline void note_alloc() {
  if (g_counting.load(std::memory_order_relaxed)) g_allocs.fetch_add(1, std::memory_order_relaxed);
}

inline void install_alloc_hooks();   // ASan's malloc hook; nothing to do otherwise

class AllocCounter {
 public:
  AllocCounter() {
    install_alloc_hooks();
    g_allocs = 0;
    g_counting = true;
  }
  ~AllocCounter() { g_counting = false; }
  long count() const { return g_allocs.load(); }
  long stop() {
    g_counting = false;
    return g_allocs.load();
  }
};
}  // namespace coman::test

#if defined(__SANITIZE_ADDRESS__)
#define COMAN_TEST_ASAN 1
#elif defined(__has_feature)
#if __has_feature(address_sanitizer)
#define COMAN_TEST_ASAN 1
#endif
#endif

#if defined(COMAN_TEST_ASAN)
#define COMAN_TEST_COUNT_MALLOC 1
extern "C" int __sanitizer_install_malloc_and_free_hooks(void (*malloc_hook)(const volatile void*, std::size_t),
                                                         void (*free_hook)(const volatile void*));
namespace coman::test {
inline void asan_malloc_hook(const volatile void*, std::size_t) { note_alloc(); }
inline void asan_free_hook(const volatile void*) {}
inline void install_alloc_hooks() {
  static const int installed = __sanitizer_install_malloc_and_free_hooks(asan_malloc_hook, asan_free_hook);
  if (!installed) std::abort();   // no count would make every allocation test pass
}
}  // namespace coman::test

#else  // !COMAN_TEST_ASAN
namespace coman::test {
inline void install_alloc_hooks() {}
}  // namespace coman::test

#if defined(__GLIBC__)
#define COMAN_TEST_COUNT_MALLOC 1
extern "C" {
void* __libc_malloc(std::size_t);
void* __libc_calloc(std::size_t, std::size_t);
void* __libc_realloc(void*, std::size_t);
void* __libc_memalign(std::size_t, std::size_t);
void* malloc(std::size_t n) noexcept {
  coman::test::note_alloc();
  return __libc_malloc(n);
}
void* calloc(std::size_t k, std::size_t n) noexcept {
  coman::test::note_alloc();
  return __libc_calloc(k, n);
}
void* realloc(void* p, std::size_t n) noexcept {
  coman::test::note_alloc();
  return __libc_realloc(p, n);
}
void* aligned_alloc(std::size_t a, std::size_t n) noexcept {
  coman::test::note_alloc();
  return __libc_memalign(a, n);
}
int posix_memalign(void** out, std::size_t a, std::size_t n) noexcept {
  coman::test::note_alloc();
  void* p = __libc_memalign(a, n);
  if (!p) return ENOMEM;
  *out = p;
  return 0;
}
}
#else
#define COMAN_TEST_COUNT_MALLOC 0
#endif

// GCC cannot see that these replacements pair malloc with free on purpose.
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wmismatched-new-delete"
__attribute__((noinline)) void* operator new(std::size_t n) {
  if (!COMAN_TEST_COUNT_MALLOC) coman::test::note_alloc();
  if (void* p = std::malloc(n ? n : 1)) return p;
  throw std::bad_alloc();
}
__attribute__((noinline)) void operator delete(void* p) noexcept { std::free(p); }
__attribute__((noinline)) void operator delete(void* p, std::size_t) noexcept { std::free(p); }
#pragma GCC diagnostic pop
#endif  // COMAN_TEST_ASAN
