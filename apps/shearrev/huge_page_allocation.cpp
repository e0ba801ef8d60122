// Large allocations of the shearrev binary on transparent huge pages (issue 16).
//
// A 10^7-sample trace is a few hundred MB of vectors that are filled once, front to back. On
// the 4 KB pages Linux gives by default that is ~10^5 page faults, and on a virtual machine (the
// kind CI and most lab servers are) each fault costs several microseconds of hypervisor time:
// measured with perf on `shearrev reversal` of a 10^7-sample TDMS file, page faults were 16 % of
// the run, more than the read-off's inner loop. With THP in its common `madvise` mode a buffer
// must ask for huge pages (MADV_HUGEPAGE); glibc's own switch for that (the tunable
// glibc.malloc.hugetlb) is read from the environment only, so the binary replaces the global
// operator new/delete: blocks of 8 MB or more are 2 MB-aligned and advised, smaller ones go to
// malloc as before. Both come from the malloc family, so operator delete is free() for all.
// The library is unchanged (the Python module and the tests use the default allocator); the
// sanitizer builds keep their own interceptors.
#include <sys/mman.h>

#include <cstddef>
#include <cstdlib>
#include <new>

#if !defined(__SANITIZE_ADDRESS__) && !defined(__SANITIZE_THREAD__) && defined(MADV_HUGEPAGE)
namespace {
constexpr std::size_t kHugePage = std::size_t{2} << 20;
constexpr std::size_t kThreshold = std::size_t{8} << 20;

void* allocate(std::size_t n) noexcept {
  if (n >= kThreshold) {
    const std::size_t rounded = (n + kHugePage - 1) / kHugePage * kHugePage;
    void* p = std::aligned_alloc(kHugePage, rounded);
    if (p != nullptr) ::madvise(p, rounded, MADV_HUGEPAGE);  // advice only; ignored if THP is off
    return p;
  }
  return std::malloc(n == 0 ? 1 : n);
}

void* allocate_or_throw(std::size_t n) {
  while (true) {
    if (void* p = allocate(n)) return p;
    std::new_handler handler = std::get_new_handler();
    if (handler == nullptr) throw std::bad_alloc();
    handler();
  }
}
}  // namespace

void* operator new(std::size_t n) { return allocate_or_throw(n); }
void* operator new[](std::size_t n) { return allocate_or_throw(n); }
void* operator new(std::size_t n, const std::nothrow_t&) noexcept { return allocate(n); }
void* operator new[](std::size_t n, const std::nothrow_t&) noexcept { return allocate(n); }
void operator delete(void* p) noexcept { std::free(p); }
void operator delete[](void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }
void operator delete[](void* p, std::size_t) noexcept { std::free(p); }
void operator delete(void* p, const std::nothrow_t&) noexcept { std::free(p); }
void operator delete[](void* p, const std::nothrow_t&) noexcept { std::free(p); }
#endif
