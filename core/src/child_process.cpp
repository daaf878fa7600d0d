#include "child_process.h"

#include <fcntl.h>
#include <poll.h>
#include <signal.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>
#include <new>
#include <utility>

#if defined(__SANITIZE_ADDRESS__)
#define PLIANT_CHILD_UNDER_ASAN 1
#elif defined(__has_feature)
#if __has_feature(address_sanitizer)
#define PLIANT_CHILD_UNDER_ASAN 1
#endif
#endif

namespace pliant::core::internal {
namespace {

// Exit statuses of the child besides 0 (answer written).
constexpr int kExitOutOfMemory = 90;
constexpr int kExitWriteFailed = 91;
constexpr int kExitThrew = 92;

double MonotonicSeconds() {
  timespec ts{};
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}

std::string Seconds(double s) {
  char buf[32];
  std::snprintf(buf, sizeof(buf), "%g", s);
  return buf;
}

// "1.0 GiB", "256 MiB".
std::string Bytes(std::int64_t bytes) {
  char buf[32];
  if (bytes >= (std::int64_t{1} << 30)) {
    std::snprintf(buf, sizeof(buf), "%.1f GiB", static_cast<double>(bytes) / (1 << 30));
  } else {
    std::snprintf(buf, sizeof(buf), "%.0f MiB", static_cast<double>(bytes) / (1 << 20));
  }
  return buf;
}

// Bytes of a process's address space (field 0 of /proc/PID/statm) or resident set (field 1);
// 0 when unknown. `pid` 0 is the calling process.
std::int64_t StatmBytes(pid_t pid, int field) {
  char path[64];
  if (pid == 0) {
    std::snprintf(path, sizeof(path), "/proc/self/statm");
  } else {
    std::snprintf(path, sizeof(path), "/proc/%d/statm", static_cast<int>(pid));
  }
  const int fd = open(path, O_RDONLY | O_CLOEXEC);
  if (fd < 0) return 0;
  char buf[128] = {};
  const ssize_t got = read(fd, buf, sizeof(buf) - 1);
  close(fd);
  if (got <= 0) return 0;
  long long pages[2] = {0, 0};
  if (std::sscanf(buf, "%lld %lld", &pages[0], &pages[1]) != 2) return 0;
  return static_cast<std::int64_t>(pages[field]) * sysconf(_SC_PAGESIZE);
}

bool WriteAll(int fd, const char* data, std::size_t size) {
  while (size > 0) {
    const ssize_t n = write(fd, data, size);
    if (n < 0) {
      if (errno == EINTR) continue;
      return false;
    }
    data += n;
    size -= static_cast<std::size_t>(n);
  }
  return true;
}

[[noreturn]] void ChildMain(int fd, const ChildLimits& limits, const ChildWork& work) {
  // The parent's handlers of fatal signals (a crash reporter, libFuzzer's, a sanitizer's) must not
  // run in the child: a crash here is the parent's to report, by the child's wait status.
  for (const int sig : {SIGSEGV, SIGBUS, SIGILL, SIGFPE, SIGABRT, SIGTRAP, SIGXCPU, SIGSYS}) {
    signal(sig, SIG_DFL);
  }
  signal(SIGPIPE, SIG_IGN);
  // The library's own diagnostics (assimp's ai_assert text before its abort) would reach the
  // user's terminal beside the caller's clear error. PLIANT_CHILD_STDERR=1 keeps them (and a
  // sanitizer's report from the child) for whoever debugs the importer.
  const char* keep = std::getenv("PLIANT_CHILD_STDERR");
  if (keep == nullptr || std::string(keep) != "1") {
    if (const int null_fd = open("/dev/null", O_WRONLY | O_CLOEXEC); null_fd >= 0) {
      dup2(null_fd, STDOUT_FILENO);
      dup2(null_fd, STDERR_FILENO);
      close(null_fd);
    }
  }
  const rlimit no_core{0, 0};
  setrlimit(RLIMIT_CORE, &no_core);
  const rlim_t cpu = static_cast<rlim_t>(std::ceil(limits.cpu_s));
  const rlimit cpu_limit{cpu, cpu + 1};
  setrlimit(RLIMIT_CPU, &cpu_limit);
#if !defined(PLIANT_CHILD_UNDER_ASAN)
  if (const std::int64_t mapped = StatmBytes(0, 0); mapped > 0) {
    const rlim_t as = static_cast<rlim_t>(mapped + limits.memory_bytes);
    const rlimit as_limit{as, as};
    setrlimit(RLIMIT_AS, &as_limit);
  }
#endif
  std::string answer;
  bool ok = false;
  try {
    ok = work(&answer);
  } catch (const std::bad_alloc&) {
    _exit(kExitOutOfMemory);
  } catch (...) {
    _exit(kExitThrew);
  }
  if (!ok) _exit(kExitOutOfMemory);
  // The answer, behind its length (8 bytes, little-endian), so a short read is detected.
  char header[8];
  const std::uint64_t size = answer.size();
  for (int k = 0; k < 8; ++k) header[k] = static_cast<char>((size >> (8 * k)) & 0xff);
  if (!WriteAll(fd, header, sizeof(header)) || !WriteAll(fd, answer.data(), answer.size())) {
    _exit(kExitWriteFailed);
  }
  _exit(0);
}

// Waits for `pid` until `deadline` (monotonic s); kills it when the deadline passes. Returns the
// wait status and sets *killed when the parent had to kill it.
int Reap(pid_t pid, double deadline, bool* killed) {
  int status = 0;
  for (;;) {
    const pid_t r = waitpid(pid, &status, WNOHANG);
    if (r == pid) return status;
    if (r < 0 && errno != EINTR) return 0;
    if (MonotonicSeconds() >= deadline && !*killed) {
      kill(pid, SIGKILL);
      *killed = true;
    }
    if (*killed) {
      while (waitpid(pid, &status, 0) < 0 && errno == EINTR) {
      }
      return status;
    }
    const timespec pause{0, 1000000};  // 1 ms
    nanosleep(&pause, nullptr);
  }
}

}  // namespace

Status RunInChildProcess(const ChildLimits& limits, const ChildWork& work, std::string* answer) {
  answer->clear();
  int fds[2];
  if (pipe2(fds, O_CLOEXEC) != 0) {
    return Status::Error(std::string("could not be started (pipe: ") + std::strerror(errno) +
                         ")");
  }
  // Flush the parent's stdio so the child's copy of the buffers is empty (the child never flushes).
  std::fflush(nullptr);
  const pid_t pid = fork();
  if (pid < 0) {
    const int err = errno;
    close(fds[0]);
    close(fds[1]);
    return Status::Error(std::string("could not be started (fork: ") + std::strerror(err) + ")");
  }
  if (pid == 0) {
    close(fds[0]);
    ChildMain(fds[1], limits, work);
  }
  close(fds[1]);

  // Read the answer until end of file or the deadline. Every 50 ms the child's resident set is
  // compared with what it inherited plus the budget: the net where RLIMIT_AS is not set (ASan)
  // and a second one where it is (a parser touching memory it mapped before the limit).
  const double deadline = MonotonicSeconds() + limits.wall_s;
  const std::int64_t resident_at_fork = StatmBytes(0, 1);
  std::string bytes;
  bool timed_out = false;
  bool too_large = false;
  bool over_memory = false;
  char buf[1 << 16];
  for (;;) {
    const double left = deadline - MonotonicSeconds();
    if (left <= 0.0) {
      timed_out = true;
      break;
    }
    pollfd p{fds[0], POLLIN, 0};
    const int ms = static_cast<int>(std::ceil(std::min(left, 0.05) * 1000.0));
    const int r = poll(&p, 1, ms);
    if (r < 0) {
      if (errno == EINTR) continue;
      break;
    }
    if (const std::int64_t resident = StatmBytes(pid, 1);
        resident > resident_at_fork + limits.memory_bytes) {
      over_memory = true;
      break;
    }
    if (r == 0) continue;  // the loop head sees the deadline
    const ssize_t n = read(fds[0], buf, sizeof(buf));
    if (n < 0) {
      if (errno == EINTR || errno == EAGAIN) continue;
      break;
    }
    if (n == 0) break;
    if (static_cast<std::int64_t>(bytes.size()) + n > limits.max_answer_bytes + 8) {
      too_large = true;
      break;
    }
    try {
      bytes.append(buf, static_cast<std::size_t>(n));
    } catch (const std::bad_alloc&) {
      too_large = true;
      break;
    }
  }
  close(fds[0]);
  bool killed = false;
  if (timed_out || too_large || over_memory) {
    kill(pid, SIGKILL);
    killed = true;
  }
  const int status = Reap(pid, MonotonicSeconds() + 5.0, &killed);

  if (timed_out) return Status::Error("did not finish within " + Seconds(limits.wall_s) + " s");
  if (over_memory) return Status::Error("needed more than " + Bytes(limits.memory_bytes) + " of memory");
  if (too_large) {
    return Status::Error("gave an answer larger than " + Bytes(limits.max_answer_bytes));
  }
  if (WIFSIGNALED(status)) {
    const int sig = WTERMSIG(status);
    if (sig == SIGXCPU) {
      return Status::Error("used more than " + Seconds(std::ceil(limits.cpu_s)) +
                           " s of CPU time");
    }
    if (sig == SIGKILL) return Status::Error("was killed by the system (signal 9)");
    if (sig == SIGINT || sig == SIGTERM || sig == SIGHUP) {
      return Status::Error(std::string("was interrupted (") + strsignal(sig) + ", signal " +
                           std::to_string(sig) + ")");
    }
    return Status::Error(std::string("crashed (") + strsignal(sig) + ", signal " +
                         std::to_string(sig) + ")");
  }
  if (WIFEXITED(status) && WEXITSTATUS(status) == kExitOutOfMemory) {
    return Status::Error("needed more than " + Bytes(limits.memory_bytes) + " of memory");
  }
  if (!WIFEXITED(status) || WEXITSTATUS(status) != 0) {
    return Status::Error("failed without an answer (exit status " +
                         std::to_string(WIFEXITED(status) ? WEXITSTATUS(status) : -1) + ")");
  }
  if (bytes.size() < 8) return Status::Error("gave an answer that was cut short");
  std::uint64_t size = 0;
  for (int k = 7; k >= 0; --k) size = (size << 8) | static_cast<unsigned char>(bytes[k]);
  if (size != bytes.size() - 8) return Status::Error("gave an answer that was cut short");
  bytes.erase(0, 8);
  *answer = std::move(bytes);
  return Status::Ok();
}

}  // namespace pliant::core::internal
