// Counting allocator for tests that prove code allocates nothing.
//
// Include in exactly one translation unit of a test executable (each
// tests/<module>/test_*.cpp is its own executable). In normal builds it
// replaces glibc's malloc family itself, so every allocation counts: operator
// new, Eigen, std containers and C code alike. ASan/UBSan and TSan builds own
// malloc (a replacement would hand the sanitizer memory it never saw
// allocated); there it replaces the global operator new/delete instead (C++
// allocations only), so the same tests still run and still fail on a C++
// allocation. CMake defines CDPR_SANITIZED in those builds; a TSan build
// without it (gcc's __SANITIZE_THREAD__, clang's __has_feature) is detected here.
//
//   cdpr::testing::AllocationWindow w;   // starts counting
//   ... code under test ...
//   EXPECT_EQ(w.stop(), 0);              // allocations seen in the window
#pragma once

#include <atomic>
#include <cstddef>
#include <cstdlib>
#include <new>

#if !defined(CDPR_SANITIZED)
#if defined(__SANITIZE_THREAD__) || defined(__SANITIZE_ADDRESS__)
#define CDPR_SANITIZED 1
#elif defined(__has_feature)
#if __has_feature(thread_sanitizer) || __has_feature(address_sanitizer)
#define CDPR_SANITIZED 1
#endif
#endif
#endif

namespace cdpr::testing {

inline std::atomic<bool> g_counting_allocations{false};
inline std::atomic<long> g_allocation_count{0};

inline void note_allocation() noexcept {
  if (g_counting_allocations.load(std::memory_order_relaxed))
    g_allocation_count.fetch_add(1, std::memory_order_relaxed);
}

// True where malloc itself is counted (not only operator new).
#if defined(CDPR_SANITIZED)
inline constexpr bool kCountsMalloc = false;
#else
inline constexpr bool kCountsMalloc = true;
#endif

class AllocationWindow {
 public:
  AllocationWindow() noexcept { start(); }
  ~AllocationWindow() { g_counting_allocations = false; }
  void start() noexcept {
    g_allocation_count = 0;
    g_counting_allocations = true;
  }
  long stop() noexcept {
    g_counting_allocations = false;
    return g_allocation_count.load();
  }
};

}  // namespace cdpr::testing

#if !defined(CDPR_SANITIZED)
extern "C" {
void* __libc_malloc(std::size_t);
void* __libc_calloc(std::size_t, std::size_t);
void* __libc_realloc(void*, std::size_t);
void* __libc_memalign(std::size_t, std::size_t);
void __libc_free(void*);

void* malloc(std::size_t n) {
  cdpr::testing::note_allocation();
  return __libc_malloc(n);
}
void* calloc(std::size_t a, std::size_t b) {
  cdpr::testing::note_allocation();
  return __libc_calloc(a, b);
}
void* realloc(void* p, std::size_t n) {
  cdpr::testing::note_allocation();
  return __libc_realloc(p, n);
}
void* memalign(std::size_t a, std::size_t n) {
  cdpr::testing::note_allocation();
  return __libc_memalign(a, n);
}
void* aligned_alloc(std::size_t a, std::size_t n) {
  cdpr::testing::note_allocation();
  return __libc_memalign(a, n);
}
int posix_memalign(void** out, std::size_t a, std::size_t n) {
  cdpr::testing::note_allocation();
  *out = __libc_memalign(a, n);
  return *out ? 0 : 12;  // ENOMEM
}
void free(void* p) { __libc_free(p); }
}
#else
void* operator new(std::size_t n) {
  cdpr::testing::note_allocation();
  if (void* p = std::malloc(n == 0 ? 1 : n)) return p;
  throw std::bad_alloc();
}
void* operator new[](std::size_t n) { return operator new(n); }
// GCC inlines these into callers under the sanitizers and then flags the
// malloc'd memory as freed "from operator delete"; it is matched by construction.
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wmismatched-new-delete"
#endif
void operator delete(void* p) noexcept { std::free(p); }
void operator delete[](void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }
void operator delete[](void* p, std::size_t) noexcept { std::free(p); }
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic pop
#endif
#endif
