// The one output writer (cdpm/io/atomic_file.hpp) under faults: a full disk (the fault hook and,
// where the machine allows a mount, a real 64 KiB tmpfs), a directory where the file should be,
// read-only and missing directories, stale outputs, and a SIGTERM while a file is being written.
// Each asserts the error's category and path and that no partial or temporary file is left.
#include <signal.h>
#include <sys/mount.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include <catch2/catch.hpp>

#include "cdpm/core/error.hpp"
#include "cdpm/io/atomic_file.hpp"
#include "test_support.hpp"

using namespace cdpm;
namespace fs = std::filesystem;

namespace {

std::string Slurp(const fs::path& p) {
  std::ifstream f(p, std::ios::binary);
  std::stringstream ss;
  ss << f.rdbuf();
  return ss.str();
}

int TmpFiles(const fs::path& dir) {
  int n = 0;
  for (const auto& e : fs::directory_iterator(dir)) n += e.path().extension() == ".tmp";
  return n;
}

// The error a call throws (category kBadInput with an empty message when it throws none).
template <class F>
Error Caught(F f) {
  try {
    f();
  } catch (const Error& e) {
    return e;
  }
  FAIL("no cdpm::Error thrown");
  return Error("");
}

// A small tmpfs mounted for a test (root only); mounted() is false where the machine does not
// allow it, and the test then says it skips.
struct SmallTmpfs {
  fs::path dir;
  bool ok = false;
  SmallTmpfs(const fs::path& where, const char* options) : dir(where) {
    fs::create_directories(dir);
    ok = ::geteuid() == 0 && ::mount("tmpfs", dir.c_str(), "tmpfs", 0, options) == 0;
  }
  bool Remount(unsigned long flags, const char* options) {
    return ::mount("tmpfs", dir.c_str(), "tmpfs", MS_REMOUNT | flags, options) == 0;
  }
  ~SmallTmpfs() {
    if (ok) ::umount(dir.c_str());
  }
};

}  // namespace

TEST_CASE("atomic writer: a complete file replaces the old one, nothing else is left", "[io]") {
  const cdpm::testing::TempDir tmp("atomic_ok");
  const fs::path p = tmp.path / "out.json";
  tmp.Write("out.json", "old");
  WriteFileAtomically(p.string(), "new contents\n");
  CHECK(Slurp(p) == "new contents\n");
  CHECK(TmpFiles(tmp.path) == 0);
  CHECK(cdpm::testing::RegisteredSignalPaths() == 0);

  // Streaming, larger than the writer's buffer.
  std::string big;
  for (int i = 0; i < 20000; ++i) big += std::to_string(i) + ",";
  {
    AtomicFileWriter w(p.string());
    for (size_t k = 0; k < big.size(); k += 777) w.Write(std::string_view(big).substr(k, 777));
    CHECK(fs::exists(w.temp_path()));
    CHECK(Slurp(p) == "new contents\n");  // nothing visible before Commit
    w.Commit();
  }
  CHECK(Slurp(p) == big);
  CHECK(TmpFiles(tmp.path) == 0);
}

TEST_CASE("atomic writer: a full disk (fault hook) throws kIo naming the file, the old file stays", "[io]") {
  const cdpm::testing::TempDir tmp("atomic_full");
  const fs::path p = tmp.path / "summary.json";
  tmp.Write("summary.json", "the previous complete run");
  for (const long long budget : {0LL, 10LL, 4096LL, 70000LL}) {
    INFO("disk budget " << budget << " bytes");
    cdpm::testing::SetDiskBudget(budget);
    const Error e = Caught([&] { WriteFileAtomically(p.string(), std::string(100000, 'x')); });
    cdpm::testing::SetDiskBudget(-1);
    CHECK(e.category() == ErrorCategory::kIo);
    CHECK(e.exit_code() == 3);
    CHECK_THAT(e.what(), Catch::Matchers::Contains("summary.json.tmp") &&
                             Catch::Matchers::Contains("No space left on device"));
    CHECK(Slurp(p) == "the previous complete run");
    CHECK(TmpFiles(tmp.path) == 0);
  }
  // A destroyed writer (an exception elsewhere) leaves no temporary file either.
  {
    AtomicFileWriter w((tmp.path / "other.csv").string());
    w.Write("a,b\n");
  }
  CHECK_FALSE(fs::exists(tmp.path / "other.csv"));
  CHECK(TmpFiles(tmp.path) == 0);
  CHECK(cdpm::testing::RegisteredSignalPaths() == 0);
}

TEST_CASE("atomic writer: a real full disk (64 KiB tmpfs)", "[io]") {
  const cdpm::testing::TempDir tmp("atomic_tmpfs");
  SmallTmpfs fs64(tmp.path / "mnt", "size=64k");
  if (!fs64.ok) {
    WARN("SKIPPED: cannot mount a tmpfs here (needs root); the fault-hook test covers the writer");
    return;
  }
  const fs::path p = fs64.dir / "trajectory.csv";
  const Error e = Caught([&] { WriteFileAtomically(p.string(), std::string(200000, 'x')); });
  CHECK(e.category() == ErrorCategory::kIo);
  CHECK_THAT(e.what(), Catch::Matchers::Contains("No space left on device"));
  CHECK_FALSE(fs::exists(p));
  CHECK(TmpFiles(fs64.dir) == 0);
  WriteFileAtomically(p.string(), "small\n");  // the space was given back
  CHECK(Slurp(p) == "small\n");
}

TEST_CASE("output checks: files, directories, read-only and missing directories", "[io]") {
  const cdpm::testing::TempDir tmp("atomic_checks");
  const std::string file = tmp.Write("a_file", "x");

  Error e = Caught([&] { PrepareOutputDirectory(file); });
  CHECK(e.category() == ErrorCategory::kBadInput);
  CHECK_THAT(e.what(), Catch::Matchers::Contains("a_file") && Catch::Matchers::Contains("not a directory"));
  e = Caught([&] { PrepareOutputDirectory(file + "/sub"); });
  CHECK(e.category() == ErrorCategory::kBadInput);

  PrepareOutputDirectory((tmp.path / "new/deeper").string());  // missing: created
  CHECK(fs::is_directory(tmp.path / "new/deeper"));
  CHECK(TmpFiles(tmp.path / "new/deeper") == 0);  // the probe is gone

  e = Caught([&] { CheckOutputFile(tmp.path.string()); });
  CHECK_THAT(e.what(), Catch::Matchers::Contains("a directory"));
  e = Caught([&] { CheckOutputFile((tmp.path / "missing/out.yaml").string()); });
  CHECK_THAT(e.what(), Catch::Matchers::Contains("missing directory"));
  CheckOutputFile(file);  // an existing file is replaced on success
  e = Caught([&] { WriteFileAtomically(tmp.path.string(), "x"); });  // rename onto a directory
  CHECK(e.category() == ErrorCategory::kIo);
  CHECK_FALSE(fs::exists(tmp.path.string() + ".tmp"));

  // Read-only: a read-only tmpfs for root (permissions do not stop root), chmod otherwise.
  const fs::path ro = tmp.path / "ro";
  SmallTmpfs mnt(ro, "size=64k");
  bool read_only = false;
  if (mnt.ok) {
    read_only = mnt.Remount(MS_RDONLY, "size=64k");
  } else if (::geteuid() != 0) {
    fs::permissions(ro, fs::perms::owner_read | fs::perms::owner_exec);
    read_only = true;
  }
  if (!read_only) {
    WARN("SKIPPED: no read-only directory can be made here");
  } else {
    e = Caught([&] { PrepareOutputDirectory(ro.string()); });
    CHECK(e.category() == ErrorCategory::kBadInput);
    CHECK_THAT(e.what(), Catch::Matchers::Contains("cannot be written"));
    e = Caught([&] { CheckOutputFile((ro / "report.json").string()); });
    CHECK(e.category() == ErrorCategory::kBadInput);
    e = Caught([&] { WriteFileAtomically((ro / "report.json").string(), "x"); });
    CHECK(e.category() == ErrorCategory::kIo);
    if (!mnt.ok) fs::permissions(ro, fs::perms::owner_all);
  }
}

TEST_CASE("stale outputs: only the tool's own names and patterns are removed", "[io]") {
  const cdpm::testing::TempDir tmp("atomic_stale");
  for (const char* f : {"summary.json", "summary.json.tmp", "designs.csv", "poses_straight.csv",
                        "poses_catenary.csv.tmp", "poses_notes.txt", "notes.txt", "my_summary.json"})
    tmp.Write(f, "old");
  fs::create_directories(tmp.path / "poses_dir.csv");  // a directory of a matching name stays
  RemoveStaleOutputs(tmp.path.string(), {"summary.json", "designs.csv", "failed.json"}, {"poses_"}, ".csv");
  for (const char* gone :
       {"summary.json", "summary.json.tmp", "designs.csv", "poses_straight.csv", "poses_catenary.csv.tmp"})
    CHECK_FALSE(fs::exists(tmp.path / gone));
  for (const char* kept : {"poses_notes.txt", "notes.txt", "my_summary.json", "poses_dir.csv"})
    CHECK(fs::exists(tmp.path / kept));
}

TEST_CASE("SIGTERM while a file is being written: the temporary file is removed, the process dies of it",
          "[io]") {
  const cdpm::testing::TempDir tmp("atomic_signal");
  const fs::path p = tmp.path / "trajectory.csv";
  const fs::path done = tmp.path / "trajectory_done.csv";
  tmp.Write("trajectory_done.csv", "complete");
  const pid_t pid = ::fork();
  REQUIRE(pid >= 0);
  if (pid == 0) {
    InstallSignalCleanup();
    AtomicFileWriter w(p.string());
    w.Write(std::string(200000, 'x'));
    const RemoveOnSignal unfinished(done.string());  // an output of a run that has not completed
    ::raise(SIGTERM);
    ::_exit(0);  // not reached
  }
  int status = 0;
  REQUIRE(::waitpid(pid, &status, 0) == pid);
  CHECK(WIFSIGNALED(status));
  CHECK(WTERMSIG(status) == SIGTERM);
  CHECK_FALSE(fs::exists(p));
  CHECK_FALSE(fs::exists(p.string() + ".tmp"));
  CHECK_FALSE(fs::exists(done));
}

TEST_CASE("error categories map to the documented exit codes", "[io]") {
  CHECK(ExitCode(ErrorCategory::kBadInput) == 2);
  CHECK(ExitCode(ErrorCategory::kSolverFailure) == 1);
  CHECK(ExitCode(ErrorCategory::kIo) == 3);
  CHECK(Error("x").category() == ErrorCategory::kBadInput);
  CHECK(Error("f", 3, "k", "e", "g", ErrorCategory::kSolverFailure).exit_code() == 1);
}
