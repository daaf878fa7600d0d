#include "pliant/core/user_file.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <filesystem>
#include <fstream>

namespace pliant::core {

namespace {

std::string KindOf(mode_t mode) {
  if (S_ISDIR(mode)) return "a directory, not a file";
  if (S_ISFIFO(mode)) return "a FIFO (named pipe), not a file";
  if (S_ISCHR(mode) || S_ISBLK(mode)) return "a device, not a file";
  if (S_ISSOCK(mode)) return "a socket, not a file";
  return "not a regular file";
}

std::string Mib(std::size_t bytes) {
  return std::to_string((bytes + (std::size_t{1} << 20) - 1) >> 20) + " MiB";
}

}  // namespace

Status ReadUserFile(const std::string& path, const std::string& what, std::size_t max_bytes,
                    std::string* out) {
  out->clear();
  auto fail = [&](const std::string& reason) {
    out->clear();
    return Status::Error(path + ": cannot read the " + what + " (" + reason + ")");
  };
  if (path.empty()) return Status::Error("cannot read the " + what + " (no path given)");
  const int fd = ::open(path.c_str(), O_RDONLY | O_NONBLOCK | O_CLOEXEC);
  if (fd < 0) {
    return fail(errno == ENOENT ? std::string("no such file") : std::string(std::strerror(errno)));
  }
  struct FdCloser {
    int fd;
    ~FdCloser() { ::close(fd); }
  } closer{fd};
  struct stat st {};
  if (::fstat(fd, &st) != 0) return fail(std::strerror(errno));
  if (!S_ISREG(st.st_mode)) return fail(KindOf(st.st_mode));
  if (static_cast<unsigned long long>(st.st_size) > max_bytes) {
    return fail("larger than " + Mib(max_bytes));
  }
  out->reserve(static_cast<std::size_t>(st.st_size));
  char buf[65536];
  for (;;) {
    const ssize_t n = ::read(fd, buf, sizeof(buf));
    if (n < 0) {
      if (errno == EINTR) continue;
      return fail(std::strerror(errno));
    }
    if (n == 0) break;
    if (out->size() + static_cast<std::size_t>(n) > max_bytes) {
      return fail("larger than " + Mib(max_bytes));
    }
    out->append(buf, static_cast<std::size_t>(n));
  }
  return Status::Ok();
}

Status WriteUserFileAtomic(const std::string& path, const std::string& text) {
  const std::string tmp = path + ".tmp-" + std::to_string(::getpid());
  {
    std::ofstream f(tmp, std::ios::binary | std::ios::trunc);
    if (!f) return Status::Error(path + ": cannot write (cannot create " + tmp + ")");
    f.write(text.data(), static_cast<std::streamsize>(text.size()));
    f.flush();
    if (!f) {
      f.close();
      std::error_code ec;
      std::filesystem::remove(tmp, ec);
      return Status::Error(path + ": cannot write (disk full?)");
    }
  }
  std::error_code ec;
  std::filesystem::rename(tmp, path, ec);
  if (ec) {
    std::error_code e2;
    std::filesystem::remove(tmp, e2);
    return Status::Error(path + ": cannot write (rename: " + ec.message() + ")");
  }
  return Status::Ok();
}

}  // namespace pliant::core
