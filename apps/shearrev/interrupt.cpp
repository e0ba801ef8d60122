// SIGINT/SIGTERM handling of the long commands (see interrupt.hpp).
#include "apps/shearrev/interrupt.hpp"

#include <unistd.h>

#include <atomic>
#include <csignal>

namespace shearrev::app {
namespace {

// Lock-free atomics are async-signal-safe (a plain sig_atomic_t would be too, but the flag is
// also read from worker threads).
std::atomic<int> g_signal{0};
static_assert(std::atomic<int>::is_always_lock_free);

extern "C" void on_signal(int signal) {
  int expected = 0;
  // The first signal only raises the flag: the command prints its one line when the
  // checkpoint is written (a step takes milliseconds).
  if (g_signal.compare_exchange_strong(expected, signal)) return;
  // The second signal: leave now. Outputs are written through temporary files and renames,
  // so nothing half-written takes the place of a file; a temporary file left behind is removed
  // by the next run in that directory.
  ::_exit(128 + signal);
}

}  // namespace

void install_interrupt_handlers() {
  struct sigaction action {};
  action.sa_handler = on_signal;
  sigemptyset(&action.sa_mask);
  action.sa_flags = SA_RESTART;
  ::sigaction(SIGINT, &action, nullptr);
  ::sigaction(SIGTERM, &action, nullptr);
}

bool interrupt_requested() { return g_signal.load(std::memory_order_relaxed) != 0; }

int interrupt_signal() { return g_signal.load(std::memory_order_relaxed); }

}  // namespace shearrev::app
