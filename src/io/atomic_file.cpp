#include "cdpm/io/atomic_file.hpp"

#include <fcntl.h>
#include <signal.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <cstring>
#include <filesystem>

#include "cdpm/core/error.hpp"

namespace cdpm {
namespace {

namespace fs = std::filesystem;

// ---- paths removed by the signal handler. A fixed table the handler can read without locks
// or allocation: state 0 free, 1 being filled, 2 registered.
constexpr int kSlots = 64;
constexpr std::size_t kPathMax = 4096;
std::atomic<int> g_state[kSlots];
char g_path[kSlots][kPathMax];

int Register(const std::string& path) {
  if (path.size() + 1 > kPathMax) return -1;
  for (int s = 0; s < kSlots; ++s) {
    int expected = 0;
    if (g_state[s].compare_exchange_strong(expected, 1)) {
      std::memcpy(g_path[s], path.c_str(), path.size() + 1);
      g_state[s].store(2);
      return s;
    }
  }
  return -1;
}

void Unregister(int slot) {
  if (slot >= 0) g_state[slot].store(0);
}

extern "C" void CleanupAndReraise(int sig) {
  const int saved = errno;
  for (int s = 0; s < kSlots; ++s) {
    if (g_state[s].load() == 2) ::unlink(g_path[s]);
  }
  errno = saved;
  struct sigaction dfl {};
  dfl.sa_handler = SIG_DFL;
  sigemptyset(&dfl.sa_mask);
  ::sigaction(sig, &dfl, nullptr);
  ::raise(sig);  // blocked while this handler runs: delivered, with the default action, on return
}

// ---- fault injection (tests): bytes that may still be written, < 0 = unlimited.
std::atomic<long long> g_budget{-1};

std::string Errno(int err) { return std::strerror(err); }

// The directory a path's file lives in ("." for a bare name).
fs::path DirOf(const std::string& path) {
  const fs::path parent = fs::path(path).parent_path();
  return parent.empty() ? fs::path(".") : parent;
}

// Creates and removes a probe file in dir; the errno of the failure, or 0.
int ProbeWritable(const fs::path& dir) {
  const fs::path probe = dir / (".cdpm_probe_" + std::to_string(::getpid()) + ".tmp");
  const int fd = ::open(probe.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0600);
  if (fd < 0) return errno;
  ::close(fd);
  ::unlink(probe.c_str());
  return 0;
}

}  // namespace

// ------------------------------------------------------------------ AtomicFileWriter

AtomicFileWriter::AtomicFileWriter(std::string path) : path_(std::move(path)), tmp_(path_ + ".tmp") {
  slot_ = Register(tmp_);  // before the file exists: a signal in between finds nothing to remove
  fd_ = ::open(tmp_.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd_ < 0) {
    const int err = errno;
    Unregister(slot_);
    slot_ = -1;
    throw Error(tmp_, 0, "", "a file that can be created", Errno(err), ErrorCategory::kIo);
  }
  buffer_.reserve(1 << 16);
}

AtomicFileWriter::~AtomicFileWriter() {
  if (fd_ >= 0) {
    ::close(fd_);
    ::unlink(tmp_.c_str());
  }
  Unregister(slot_);
}

void AtomicFileWriter::Fail(const std::string& what, int err) {
  if (fd_ >= 0) ::close(fd_);
  fd_ = -1;
  ::unlink(tmp_.c_str());
  Unregister(slot_);
  slot_ = -1;
  throw Error(what, 0, "", "an output written completely", Errno(err), ErrorCategory::kIo);
}

void AtomicFileWriter::Write(std::string_view text) {
  CDPM_DEMAND(fd_ >= 0, "AtomicFileWriter::Write after Commit or a failure");
  if (buffer_.size() + text.size() > (1u << 16)) Flush();
  if (text.size() >= (1u << 16)) {
    buffer_.assign(text);
    Flush();
  } else {
    buffer_.append(text);
  }
}

void AtomicFileWriter::Flush() {
  const char* p = buffer_.data();
  std::size_t left = buffer_.size();
  while (left > 0) {
    std::size_t n = left;
    bool full = false;
    long long budget = g_budget.load();
    while (budget >= 0) {  // fault injection: a disk with `budget` bytes free
      n = static_cast<std::size_t>(std::min<long long>(budget, static_cast<long long>(left)));
      if (g_budget.compare_exchange_weak(budget, budget - static_cast<long long>(n))) break;
    }
    if (budget >= 0 && n < left) full = true;
    if (n == 0 && full) Fail(tmp_, ENOSPC);
    const ssize_t w = ::write(fd_, p, n);
    if (w < 0) {
      if (errno == EINTR) continue;
      Fail(tmp_, errno);
    }
    p += w;
    left -= static_cast<std::size_t>(w);
    if (full && static_cast<std::size_t>(w) == n) Fail(tmp_, ENOSPC);
  }
  buffer_.clear();
}

void AtomicFileWriter::Commit() {
  CDPM_DEMAND(fd_ >= 0, "AtomicFileWriter::Commit twice or after a failure");
  Flush();
  if (::fsync(fd_) != 0) Fail(tmp_, errno);
  const int fd = fd_;
  fd_ = -1;
  if (::close(fd) != 0) Fail(tmp_, errno);
  if (std::rename(tmp_.c_str(), path_.c_str()) != 0) Fail(path_, errno);
  Unregister(slot_);
  slot_ = -1;
  // The rename itself is durable only once the directory is.
  const int dfd = ::open(DirOf(path_).c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (dfd >= 0) {
    const int rc = ::fsync(dfd), err = errno;
    ::close(dfd);
    if (rc != 0 && err != EINVAL && err != ENOTSUP && err != EROFS)
      throw Error(path_, 0, "", "an output written durably (fsync of its directory)", Errno(err),
                  ErrorCategory::kIo);
  }
}

void WriteFileAtomically(const std::string& path, std::string_view text) {
  AtomicFileWriter w(path);
  w.Write(text);
  w.Commit();
}

// ------------------------------------------------------------------ checks before a run

void PrepareOutputDirectory(const std::string& dir, const std::string& what) {
  std::error_code ec;
  const fs::file_status st = fs::status(dir, ec);
  if (fs::exists(st) && !fs::is_directory(st))
    throw Error(dir, 0, "", what, "a file that is not a directory");
  if (!fs::exists(st)) {
    fs::create_directories(dir, ec);
    if (ec) throw Error(dir, 0, "", what, "a directory that cannot be created: " + ec.message());
  }
  if (const int err = ProbeWritable(dir))
    throw Error(dir, 0, "", what, "a directory that cannot be written: " + Errno(err));
}

void CheckOutputFile(const std::string& path, const std::string& what) {
  std::error_code ec;
  const fs::file_status st = fs::status(path, ec);
  if (fs::is_directory(st)) throw Error(path, 0, "", what, "a directory");
  if (fs::exists(st) && !fs::is_regular_file(st)) throw Error(path, 0, "", what, "an existing special file");
  const fs::path dir = DirOf(path);
  const fs::file_status ds = fs::status(dir, ec);
  if (!fs::exists(ds)) throw Error(path, 0, "", what, "a missing directory '" + dir.string() + "'");
  if (!fs::is_directory(ds))
    throw Error(path, 0, "", what, "'" + dir.string() + "', which is not a directory");
  if (const int err = ProbeWritable(dir))
    throw Error(path, 0, "", what, "a directory that cannot be written: " + Errno(err));
}

void RemoveStaleOutputs(const std::string& dir, const std::vector<std::string>& names,
                        const std::vector<std::string>& prefixes, const std::string& suffix) {
  auto remove = [](const fs::path& p) {
    std::error_code ec;
    const fs::file_status st = fs::symlink_status(p, ec);
    if (!fs::exists(st) || fs::is_directory(st)) return;
    if (!fs::remove(p, ec) && ec)
      throw Error(p.string(), 0, "", "an earlier output that can be removed", ec.message(),
                  ErrorCategory::kIo);
  };
  for (const std::string& n : names) {
    remove(fs::path(dir) / n);
    remove(fs::path(dir) / (n + ".tmp"));
  }
  if (prefixes.empty()) return;
  std::error_code ec;
  std::vector<fs::path> hits;
  for (const fs::directory_entry& e : fs::directory_iterator(dir, ec)) {
    const std::string name = e.path().filename().string();
    for (const std::string& pre : prefixes) {
      auto ends = [&](const std::string& s) {
        return name.size() >= pre.size() + s.size() && name.compare(name.size() - s.size(), s.size(), s) == 0;
      };
      if (name.rfind(pre, 0) == 0 && (ends(suffix) || ends(suffix + ".tmp"))) hits.push_back(e.path());
    }
  }
  for (const fs::path& p : hits) remove(p);
}

// ------------------------------------------------------------------ signals

void InstallSignalCleanup() {
  static std::atomic<bool> installed{false};
  if (installed.exchange(true)) return;
  struct sigaction sa {};
  sa.sa_handler = CleanupAndReraise;
  sigemptyset(&sa.sa_mask);
  for (const int sig : {SIGINT, SIGTERM, SIGHUP}) sigaddset(&sa.sa_mask, sig);
  sa.sa_flags = 0;
  for (const int sig : {SIGINT, SIGTERM, SIGHUP}) ::sigaction(sig, &sa, nullptr);
}

RemoveOnSignal::RemoveOnSignal(const std::string& path) : slot_(path.empty() ? -1 : Register(path)) {}
RemoveOnSignal::~RemoveOnSignal() { Unregister(slot_); }

namespace testing {
void SetDiskBudget(long long bytes) { g_budget.store(bytes < 0 ? -1 : bytes); }
int RegisteredSignalPaths() {
  int n = 0;
  for (int s = 0; s < kSlots; ++s) n += g_state[s].load() == 2;
  return n;
}
}  // namespace testing

}  // namespace cdpm
