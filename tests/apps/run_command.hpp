#pragma once
/// Runs a program for end-to-end tests and captures its exit code, stdout and stderr.
///
///   auto r = shearrev::testing::run({shearrev_binary().string(), "info", "x.h5", "--json"});
///   EXPECT_EQ(r.exit_code, 0) << r.stderr_text;
///
/// The program is started directly with posix_spawn (no shell, so arguments need no quoting);
/// stdout and stderr are read concurrently through pipes with poll() so a chatty program cannot
/// deadlock on a full pipe. stdin is `RunOptions::stdin_text` (empty: /dev/null-like EOF).
#include <fcntl.h>
#include <poll.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <csignal>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

#include "test_paths.hpp"

extern char** environ;

namespace shearrev::testing {

/// The whole content of a file (binary), "" when it cannot be read.
inline std::string read_text_file(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

struct RunResult {
  int exit_code = -1;       ///< the exit status; 128 + signal number when killed by a signal
  std::string stdout_text;  ///< everything written to stdout
  std::string stderr_text;  ///< everything written to stderr
  /// Non-empty lines of stderr (for "exactly one line on stderr" checks).
  [[nodiscard]] std::vector<std::string> stderr_lines() const {
    std::vector<std::string> lines;
    std::size_t start = 0;
    while (start < stderr_text.size()) {
      std::size_t end = stderr_text.find('\n', start);
      if (end == std::string::npos) end = stderr_text.size();
      if (end > start) lines.push_back(stderr_text.substr(start, end - start));
      start = end + 1;
    }
    return lines;
  }
};

struct RunOptions {
  std::string stdin_text;         ///< written to the program's stdin, then stdin is closed
  std::string working_directory;  ///< "" = the test's current directory
};

namespace detail {
inline void throw_errno(const char* what) {
  throw std::runtime_error(std::string("run(): ") + what + ": " + std::strerror(errno));
}
}  // namespace detail

/// Runs `argv[0]` (a path, or a name looked up in PATH) with arguments `argv[1..]` and waits for
/// it. Throws std::runtime_error only when the program cannot be started at all.
inline RunResult run(const std::vector<std::string>& argv, const RunOptions& options = {}) {
  if (argv.empty()) throw std::invalid_argument("run(): empty argv");
  int out_pipe[2];
  int err_pipe[2];
  int in_pipe[2];
  if (::pipe2(out_pipe, O_CLOEXEC) != 0 || ::pipe2(err_pipe, O_CLOEXEC) != 0 ||
      ::pipe2(in_pipe, O_CLOEXEC) != 0) {
    detail::throw_errno("pipe");
  }
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_adddup2(&actions, in_pipe[0], STDIN_FILENO);
  posix_spawn_file_actions_adddup2(&actions, out_pipe[1], STDOUT_FILENO);
  posix_spawn_file_actions_adddup2(&actions, err_pipe[1], STDERR_FILENO);
  std::vector<std::string> args = argv;
  if (!options.working_directory.empty()) {
    // posix_spawn_file_actions_addchdir_np exists only in newer glibc; go through `env -C`.
    args.insert(args.begin(), {"env", "-C", options.working_directory});
  }
  std::vector<char*> c_args;
  for (auto& a : args) c_args.push_back(a.data());
  c_args.push_back(nullptr);
  // A program that exits before reading all of stdin must not kill the test with SIGPIPE; the
  // child gets the default disposition back.
  ::signal(SIGPIPE, SIG_IGN);
  posix_spawnattr_t attributes;
  posix_spawnattr_init(&attributes);
  sigset_t default_signals;
  sigemptyset(&default_signals);
  sigaddset(&default_signals, SIGPIPE);
  posix_spawnattr_setsigdefault(&attributes, &default_signals);
  posix_spawnattr_setflags(&attributes, POSIX_SPAWN_SETSIGDEF);
  pid_t pid = 0;
  const int spawned =
      ::posix_spawnp(&pid, c_args[0], &actions, &attributes, c_args.data(), environ);
  posix_spawn_file_actions_destroy(&actions);
  posix_spawnattr_destroy(&attributes);
  ::close(in_pipe[0]);
  ::close(out_pipe[1]);
  ::close(err_pipe[1]);
  if (spawned != 0) {
    ::close(in_pipe[1]);
    ::close(out_pipe[0]);
    ::close(err_pipe[0]);
    errno = spawned;
    detail::throw_errno(("cannot start " + args[0]).c_str());
  }

  RunResult result;
  std::size_t stdin_written = 0;
  int in_fd = in_pipe[1];
  if (options.stdin_text.empty()) {
    ::close(in_fd);
    in_fd = -1;
  } else {
    ::fcntl(in_fd, F_SETFL, O_NONBLOCK);
  }
  int out_fd = out_pipe[0];
  int err_fd = err_pipe[0];
  char buffer[65536];
  while (out_fd >= 0 || err_fd >= 0 || in_fd >= 0) {
    pollfd fds[3];
    int n = 0;
    if (out_fd >= 0) fds[n++] = {out_fd, POLLIN, 0};
    if (err_fd >= 0) fds[n++] = {err_fd, POLLIN, 0};
    if (in_fd >= 0) fds[n++] = {in_fd, POLLOUT, 0};
    if (::poll(fds, static_cast<nfds_t>(n), -1) < 0) {
      if (errno == EINTR) continue;
      detail::throw_errno("poll");
    }
    for (int k = 0; k < n; ++k) {
      if (fds[k].revents == 0) continue;
      if (fds[k].fd == in_fd) {
        const ssize_t w = ::write(in_fd, options.stdin_text.data() + stdin_written,
                                  options.stdin_text.size() - stdin_written);
        if (w > 0) stdin_written += static_cast<std::size_t>(w);
        if (w < 0 && errno != EAGAIN && errno != EINTR) stdin_written = options.stdin_text.size();
        if (stdin_written == options.stdin_text.size()) {
          ::close(in_fd);
          in_fd = -1;
        }
        continue;
      }
      const ssize_t r = ::read(fds[k].fd, buffer, sizeof buffer);
      if (r < 0 && (errno == EINTR || errno == EAGAIN)) continue;
      if (r <= 0) {
        ::close(fds[k].fd);
        (fds[k].fd == out_fd ? out_fd : err_fd) = -1;
        continue;
      }
      (fds[k].fd == out_fd ? result.stdout_text : result.stderr_text)
          .append(buffer, static_cast<std::size_t>(r));
    }
  }
  int status = 0;
  while (::waitpid(pid, &status, 0) < 0) {
    if (errno != EINTR) detail::throw_errno("waitpid");
  }
  if (WIFEXITED(status)) {
    result.exit_code = WEXITSTATUS(status);
  } else if (WIFSIGNALED(status)) {
    result.exit_code = 128 + WTERMSIG(status);
  }
  return result;
}

/// Runs the built `shearrev` binary with `args` (without the program name).
inline RunResult run_shearrev(const std::vector<std::string>& args,
                              const RunOptions& options = {}) {
  std::vector<std::string> argv = {shearrev_binary().string()};
  argv.insert(argv.end(), args.begin(), args.end());
  return run(argv, options);
}

/// A program running in the background (for fault tests: signal or kill it mid-run). Its
/// stdout and stderr go to files beside `log_prefix` (".out", ".err"); stdin is /dev/null.
/// The destructor kills a process still running.
class Background {
 public:
  Background(const std::vector<std::string>& argv, const std::filesystem::path& log_prefix)
      : out_(log_prefix.string() + ".out"), err_(log_prefix.string() + ".err") {
    posix_spawn_file_actions_t actions;
    posix_spawn_file_actions_init(&actions);
    posix_spawn_file_actions_addopen(&actions, STDIN_FILENO, "/dev/null", O_RDONLY, 0);
    posix_spawn_file_actions_addopen(&actions, STDOUT_FILENO, out_.c_str(),
                                     O_WRONLY | O_CREAT | O_TRUNC, 0644);
    posix_spawn_file_actions_addopen(&actions, STDERR_FILENO, err_.c_str(),
                                     O_WRONLY | O_CREAT | O_TRUNC, 0644);
    std::vector<std::string> args = argv;
    std::vector<char*> c_args;
    for (auto& a : args) c_args.push_back(a.data());
    c_args.push_back(nullptr);
    posix_spawnattr_t attributes;
    posix_spawnattr_init(&attributes);
    sigset_t default_signals;
    sigemptyset(&default_signals);
    sigaddset(&default_signals, SIGPIPE);
    sigaddset(&default_signals, SIGINT);
    sigaddset(&default_signals, SIGTERM);
    posix_spawnattr_setsigdefault(&attributes, &default_signals);
    posix_spawnattr_setflags(&attributes, POSIX_SPAWN_SETSIGDEF);
    const int spawned =
        ::posix_spawnp(&pid_, c_args[0], &actions, &attributes, c_args.data(), environ);
    posix_spawn_file_actions_destroy(&actions);
    posix_spawnattr_destroy(&attributes);
    if (spawned != 0) {
      errno = spawned;
      detail::throw_errno(("cannot start " + args[0]).c_str());
    }
  }
  Background(const Background&) = delete;
  Background& operator=(const Background&) = delete;
  ~Background() {
    if (pid_ > 0 && running()) {
      ::kill(pid_, SIGKILL);
      (void)wait();
    }
  }
  /// True while the process has not exited (reaps it when it has).
  bool running() {
    if (exited_) return false;
    int status = 0;
    const pid_t r = ::waitpid(pid_, &status, WNOHANG);
    if (r == pid_) {
      exited_ = true;
      status_ = status;
      return false;
    }
    return r == 0;
  }
  void signal(int signal_number) const { ::kill(pid_, signal_number); }
  /// Waits for the exit; exit_code is 128 + signal when killed by one.
  RunResult wait() {
    if (!exited_) {
      int status = 0;
      while (::waitpid(pid_, &status, 0) < 0) {
        if (errno != EINTR) detail::throw_errno("waitpid");
      }
      exited_ = true;
      status_ = status;
    }
    RunResult result;
    if (WIFEXITED(status_)) result.exit_code = WEXITSTATUS(status_);
    if (WIFSIGNALED(status_)) result.exit_code = 128 + WTERMSIG(status_);
    result.stdout_text = read_text_file(out_);
    result.stderr_text = read_text_file(err_);
    return result;
  }

 private:
  std::string out_, err_;
  pid_t pid_ = 0;
  bool exited_ = false;
  int status_ = 0;
};

/// Starts the built `shearrev` binary with `args` in the background.
inline std::unique_ptr<Background> start_shearrev(const std::vector<std::string>& args,
                                                  const std::filesystem::path& log_prefix) {
  std::vector<std::string> argv = {shearrev_binary().string()};
  argv.insert(argv.end(), args.begin(), args.end());
  return std::make_unique<Background>(argv, log_prefix);
}

}  // namespace shearrev::testing
