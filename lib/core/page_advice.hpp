#pragma once
/// Advice to Linux about large sample buffers that are about to be filled (madvise): where it
/// is not available the calls do nothing, and in every case the data are unchanged. Filling a
/// fresh buffer costs the kernel zeroing each page on its first touch (on a virtual machine
/// ~0.5 GB/s, more than writing the samples), so these let the pages be huge and let several
/// threads take that cost for one buffer.
#include <sys/mman.h>
#include <unistd.h>

#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <thread>
#include <vector>

namespace shearrev {

namespace detail {
/// madvise(`advice`) on the `alignment`-aligned interior of [data, data + bytes).
inline void advise_interior(void* data, std::size_t bytes, std::uintptr_t alignment, int advice) {
  const auto begin = reinterpret_cast<std::uintptr_t>(data);
  const std::uintptr_t first = (begin + alignment - 1) / alignment * alignment;
  const std::uintptr_t last = (begin + bytes) / alignment * alignment;
  if (data != nullptr && last > first) {
    ::madvise(reinterpret_cast<void*>(first), last - first, advice);  // NOLINT
  }
}
}  // namespace detail

/// Asks Linux to back the 2 MB-aligned interior of a large, not yet touched buffer with
/// transparent huge pages (MADV_HUGEPAGE; ignored where THP is off). Filling a 160 MB channel
/// then takes ~80 page faults instead of ~40 000, which on a virtual machine cost more than the
/// parse itself (measured: 17 % of reading a 240 MB CSV).
inline void advise_huge_pages(void* data, std::size_t bytes) {
#ifdef MADV_HUGEPAGE
  detail::advise_interior(data, bytes, std::uintptr_t{2} << 20, MADV_HUGEPAGE);
#else
  (void)data;
  (void)bytes;
#endif
}

/// Faults in the whole pages inside a large, not yet touched buffer for writing
/// (MADV_POPULATE_WRITE, Linux 5.14; elsewhere the first writes fault them in as before), so
/// that threads can each take the page faults of their own part of a buffer that one thread
/// then fills.
inline void populate_for_writing(void* data, std::size_t bytes) {
#ifdef MADV_POPULATE_WRITE
  detail::advise_interior(data, bytes, static_cast<std::uintptr_t>(::sysconf(_SC_PAGESIZE)),
                          MADV_POPULATE_WRITE);
#else
  (void)data;
  (void)bytes;
#endif
}

/// populate_for_writing of a buffer in `threads` equal parts, one per thread (the calling one
/// included); one thread for buffers under 16 MB, where starting a thread costs more.
inline void populate_for_writing(void* data, std::size_t bytes, unsigned threads) {
  constexpr std::size_t kMinBytesPerThread = std::size_t{8} << 20;
  const std::size_t parts =
      std::clamp<std::size_t>(bytes / kMinBytesPerThread, 1, std::max(1u, threads));
  if (parts < 2) {
    populate_for_writing(data, bytes);
    return;
  }
  auto* base = static_cast<char*>(data);
  const std::size_t part = bytes / parts;
  std::vector<std::thread> pool;
  pool.reserve(parts - 1);
  for (std::size_t k = 1; k < parts; ++k) {
    const std::size_t size = k + 1 < parts ? part : bytes - k * part;
    pool.emplace_back([=] { populate_for_writing(base + k * part, size); });
  }
  populate_for_writing(base, part);
  for (std::thread& thread : pool) thread.join();
}

}  // namespace shearrev
