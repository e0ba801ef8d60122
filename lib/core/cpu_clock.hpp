#pragma once
/// The CPU clock of the calling thread, the one clock of run figures that must stay meaningful
/// on a loaded machine (a sweep runs several single-threaded simulations in parallel threads;
/// each gets its own CPU time).
#include <ctime>

namespace shearrev {

/// CPU seconds consumed by the calling thread so far (CLOCK_THREAD_CPUTIME_ID) [s].
inline double thread_cpu_seconds() {
  timespec ts{};
  ::clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}

}  // namespace shearrev
