// Allocation counting for the no-allocation tests: the test binary interposes glibc's
// malloc/calloc/realloc (which also counts operator new). AddressSanitizer owns malloc, so
// counting is off in sanitizer builds. Include in exactly one file of a test executable.
#pragma once
#include <atomic>
#include <cstddef>

#if defined(__SANITIZE_ADDRESS__)
#define TDCTM_COUNT_MALLOC 0
#elif defined(__has_feature)
#if __has_feature(address_sanitizer)
#define TDCTM_COUNT_MALLOC 0
#endif
#endif
#ifndef TDCTM_COUNT_MALLOC
#define TDCTM_COUNT_MALLOC 1
#endif

#if TDCTM_COUNT_MALLOC
namespace {
std::atomic<long> g_allocations{0};
std::atomic<bool> g_counting{false};
}  // namespace
extern "C" {
void* __libc_malloc(std::size_t);
void* __libc_calloc(std::size_t, std::size_t);
void* __libc_realloc(void*, std::size_t);
void* malloc(std::size_t n) {
  if (g_counting.load(std::memory_order_relaxed)) g_allocations.fetch_add(1);
  return __libc_malloc(n);
}
void* calloc(std::size_t a, std::size_t b) {
  if (g_counting.load(std::memory_order_relaxed)) g_allocations.fetch_add(1);
  return __libc_calloc(a, b);
}
void* realloc(void* p, std::size_t n) {
  if (g_counting.load(std::memory_order_relaxed)) g_allocations.fetch_add(1);
  return __libc_realloc(p, n);
}
}
#endif
