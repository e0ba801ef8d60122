#pragma once
/// SIGINT and SIGTERM for the long commands (`simulate`, `sweep`): the first signal asks the
/// work to stop at its next step, write a checkpoint and exit with kInterruptedExitCode; a
/// second SIGINT or SIGTERM exits at once (exit code 128 + signal), removing nothing.
namespace shearrev::app {

/// The exit code of a command stopped by a signal after writing its checkpoint (EX_TEMPFAIL of
/// sysexits.h: "try again later"; rerunning the same command continues the work).
inline constexpr int kInterruptedExitCode = 75;

/// Installs the handlers (idempotent). Until then the default actions apply.
void install_interrupt_handlers();

/// True once SIGINT or SIGTERM arrived (async-signal-safe to read, cheap to poll per step).
[[nodiscard]] bool interrupt_requested();

/// The signal that arrived first (SIGINT or SIGTERM), 0 if none.
[[nodiscard]] int interrupt_signal();

}  // namespace shearrev::app
