// Counts the allocations of the calling thread (the library is linked statically, so its
// std::vectors come here), so a test can assert that a call never allocates; other threads (a
// GL driver's, say) are not counted. It replaces the global operator new and delete, every
// unaligned form (a library in the process may free with one form what it got from another):
// include it in one file of a test program only.
#pragma once
#include <cstdlib>
#include <new>

namespace sbt {
inline thread_local long t_allocations = 0;
inline long allocations() {
  return t_allocations;
}
// When >= 0, the allocation after that many more fails (once), as when memory runs out.
inline thread_local long t_fail_after = -1;
inline void* counted_malloc(size_t n) noexcept {
  ++t_allocations;
  if (t_fail_after >= 0 && t_fail_after-- == 0) return nullptr;
  return std::malloc(n ? n : 1);
}
}  // namespace sbt

// These operators pair malloc with free by design; GCC 11+ (at -O2 -g) sees the replaced new
// inlined into a delete and reports a mismatch that is not one.
#if defined(__GNUC__) && !defined(__clang__) && __GNUC__ >= 11
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wmismatched-new-delete"
#endif

void* operator new(size_t n) {
  if (void* p = sbt::counted_malloc(n)) return p;
  throw std::bad_alloc();
}
void* operator new[](size_t n) {
  if (void* p = sbt::counted_malloc(n)) return p;
  throw std::bad_alloc();
}
void* operator new(size_t n, const std::nothrow_t&) noexcept {
  return sbt::counted_malloc(n);
}
void* operator new[](size_t n, const std::nothrow_t&) noexcept {
  return sbt::counted_malloc(n);
}
void operator delete(void* p) noexcept {
  std::free(p);
}
void operator delete[](void* p) noexcept {
  std::free(p);
}
void operator delete(void* p, size_t) noexcept {
  std::free(p);
}
void operator delete[](void* p, size_t) noexcept {
  std::free(p);
}
void operator delete(void* p, const std::nothrow_t&) noexcept {
  std::free(p);
}
void operator delete[](void* p, const std::nothrow_t&) noexcept {
  std::free(p);
}

#if defined(__GNUC__) && !defined(__clang__) && __GNUC__ >= 11
#pragma GCC diagnostic pop
#endif
