// Counting replacements of the global operator new/delete, and on glibc of malloc/calloc/realloc, for
// tests that prove "no allocation". Eigen's aligned allocator calls std::malloc, not operator new, so
// counting operator new alone would miss a heap Eigen temporary.
//
// Include this header in exactly one translation unit per test binary (each tests/cpp/test_*.cpp is its
// own binary). ssvplan_test::g_allocations counts every operator new call of the process and, except
// under AddressSanitizer (which owns malloc), every malloc, calloc and realloc call;
// ssvplan_test::t_allocations counts the same calls of the calling thread only (for a cycle that must not
// allocate beside a worker thread that may).
#pragma once

#include <atomic>
#include <cstdlib>
#include <new>

// The replacements pair malloc/aligned_alloc with free by design; GCC cannot see that through inlining.
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic ignored "-Wmismatched-new-delete"
#endif

namespace ssvplan_test {

inline std::atomic<long> g_allocations{0};
inline thread_local long t_allocations = 0;

inline void count_allocation() noexcept {
  g_allocations.fetch_add(1, std::memory_order_relaxed);
  ++t_allocations;
}

#if defined(__GLIBC__) && !defined(__SANITIZE_ADDRESS__)
#define SSVPLAN_TEST_COUNTS_MALLOC 1
#endif

inline void* counted(std::size_t size) {
  count_allocation();
  if (void* p = std::malloc(size == 0 ? 1 : size)) return p;
  throw std::bad_alloc();
}

inline void* counted_aligned(std::size_t size, std::align_val_t al) {
  count_allocation();
  const std::size_t a = static_cast<std::size_t>(al);
  if (void* p = std::aligned_alloc(a, (size + a - 1) / a * a)) return p;
  throw std::bad_alloc();
}

}  // namespace ssvplan_test

void* operator new(std::size_t size) { return ssvplan_test::counted(size); }
void* operator new[](std::size_t size) { return ssvplan_test::counted(size); }
void* operator new(std::size_t size, const std::nothrow_t&) noexcept {
  try {
    return ssvplan_test::counted(size);
  } catch (...) {
    return nullptr;
  }
}
void* operator new[](std::size_t size, const std::nothrow_t&) noexcept {
  try {
    return ssvplan_test::counted(size);
  } catch (...) {
    return nullptr;
  }
}
void* operator new(std::size_t size, std::align_val_t al) { return ssvplan_test::counted_aligned(size, al); }
void* operator new[](std::size_t size, std::align_val_t al) { return ssvplan_test::counted_aligned(size, al); }
void operator delete(void* p) noexcept { std::free(p); }
void operator delete[](void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }
void operator delete[](void* p, std::size_t) noexcept { std::free(p); }
void operator delete(void* p, std::align_val_t) noexcept { std::free(p); }
void operator delete[](void* p, std::align_val_t) noexcept { std::free(p); }
void operator delete(void* p, std::size_t, std::align_val_t) noexcept { std::free(p); }
void operator delete[](void* p, std::size_t, std::align_val_t) noexcept { std::free(p); }

#ifdef SSVPLAN_TEST_COUNTS_MALLOC
extern "C" {
void* __libc_malloc(std::size_t size);
void* __libc_calloc(std::size_t count, std::size_t size);
void* __libc_realloc(void* p, std::size_t size);
void* malloc(std::size_t size) noexcept {
  ssvplan_test::count_allocation();
  return __libc_malloc(size);
}
void* calloc(std::size_t count, std::size_t size) noexcept {
  ssvplan_test::count_allocation();
  return __libc_calloc(count, size);
}
void* realloc(void* p, std::size_t size) noexcept {
  ssvplan_test::count_allocation();
  return __libc_realloc(p, size);
}
}
#endif
