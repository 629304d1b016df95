// Fault injection on the tools' outputs (docs/guarantees.md): output paths that are files or
// directories, read-only directories, a full disk (a small tmpfs, where the machine allows a
// mount; otherwise the test says it skips), stale outputs of an earlier run, a SIGTERM in the
// middle of a run. Each asserts the exit status and that no stale, partial or temporary file is
// left where a result would be read.
#include <signal.h>
#include <sys/mount.h>
#include <sys/wait.h>
#include <unistd.h>

#include <array>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include <catch2/catch.hpp>

#include "test_support.hpp"

namespace fs = std::filesystem;
using Catch::Matchers::Contains;

namespace {

std::string Data(const std::string& name) { return std::string(CDPM_DATA_DIR) + "/" + name; }
std::string Exe(const std::string& name) { return std::string(CDPM_BINARY_DIR) + "/apps/" + name; }

struct Run {
  int status = -1;
  std::string out;
};

Run Exec(const std::string& exe, const std::string& args) {
  Run r;
  const std::string cmd = Exe(exe) + " " + args + " 2>&1";
  FILE* p = popen(cmd.c_str(), "r");
  REQUIRE(p != nullptr);
  std::array<char, 4096> buf{};
  size_t got;
  while ((got = fread(buf.data(), 1, buf.size(), p)) > 0) r.out.append(buf.data(), got);
  const int st = pclose(p);
  r.status = WIFEXITED(st) ? WEXITSTATUS(st) : -1;
  return r;
}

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

// A small tmpfs (root only). ok is false where the machine does not allow the mount.
struct SmallTmpfs {
  fs::path dir;
  bool ok = false;
  SmallTmpfs(const fs::path& where, const char* options) : dir(where) {
    fs::create_directories(dir);
    ok = ::geteuid() == 0 && ::mount("tmpfs", dir.c_str(), "tmpfs", 0, options) == 0;
  }
  bool ReadOnly() { return ::mount("tmpfs", dir.c_str(), "tmpfs", MS_REMOUNT | MS_RDONLY, "size=64k") == 0; }
  // Fills the file system completely (an empty file can still be created: no blocks needed).
  void Fill() {
    std::FILE* f = std::fopen((dir / "filler").c_str(), "wb");
    const std::string block(4096, 'f');
    while (f && std::fwrite(block.data(), 1, block.size(), f) == block.size() && std::fflush(f) == 0) {
    }
    if (f) std::fclose(f);
  }
  ~SmallTmpfs() {
    if (ok) ::umount(dir.c_str());
  }
};

// A read-only directory: a read-only tmpfs for root (permissions do not stop root), chmod
// otherwise. Returns false (and warns) where neither works.
bool MakeReadOnly(SmallTmpfs& mnt) {
  if (mnt.ok) return mnt.ReadOnly();
  if (::geteuid() != 0) {
    fs::permissions(mnt.dir, fs::perms::owner_read | fs::perms::owner_exec);
    return true;
  }
  return false;
}

}  // namespace

TEST_CASE("cdpm_dyn: --out a file or a read-only directory exits 2 before the run", "[apps]") {
  const cdpm::testing::TempDir tmp("fault_dyn_paths");
  const std::string file = tmp.Write("a_file", "keep me");
  Run r = Exec("cdpm_dyn", Data("compare/point4.yaml") + " --t-end 0.1 --out " + file);
  INFO(r.out);
  CHECK(r.status == 2);
  CHECK_THAT(r.out, Contains("a_file") && Contains("not a directory"));
  CHECK(Slurp(file) == "keep me");

  SmallTmpfs ro(tmp.path / "ro", "size=64k");
  if (!MakeReadOnly(ro)) {
    WARN("SKIPPED: no read-only directory can be made here");
  } else {
    r = Exec("cdpm_dyn", Data("compare/point4.yaml") + " --t-end 0.1 --out " + ro.dir.string());
    INFO(r.out);
    CHECK(r.status == 2);
    CHECK_THAT(r.out, Contains("cannot be written"));
    if (!ro.ok) fs::permissions(ro.dir, fs::perms::owner_all);
  }
}

TEST_CASE("cdpm_dyn: a full disk exits 3 and leaves no result, not a 0-byte summary.json", "[apps]") {
  const cdpm::testing::TempDir tmp("fault_dyn_full");
  SmallTmpfs disk(tmp.path / "disk", "size=16k");
  if (!disk.ok) {
    WARN("SKIPPED: cannot mount a small tmpfs here (needs root); tests/io covers the writer's fault hook");
    return;
  }
  std::ofstream(disk.dir / "summary.json") << "{\"status\":\"ok\"}  (an earlier run)";
  const Run r = Exec("cdpm_dyn", Data("compare/point4.yaml") + " --t-end 1 --out " + disk.dir.string());
  INFO(r.out);
  CHECK(r.status == 3);
  CHECK_THAT(r.out, Contains("No space left on device") && Contains("no result written"));
  CHECK_FALSE(fs::exists(disk.dir / "summary.json"));
  CHECK_FALSE(fs::exists(disk.dir / "trajectory.csv"));
  CHECK(TmpFiles(disk.dir) == 0);
}

TEST_CASE(
    "cdpm_dyn: stale results go at the start, and SIGTERM mid-run leaves no result and no temporary file",
    "[apps]") {
  const cdpm::testing::TempDir tmp("fault_dyn_kill");
  const fs::path out = tmp.path / "out";
  fs::create_directories(out);
  for (const char* f : {"summary.json", "trajectory.csv", "profiles.csv.tmp", "notes.txt"})
    std::ofstream(out / f) << "old";
  const pid_t pid = ::fork();
  REQUIRE(pid >= 0);
  if (pid == 0) {
    std::freopen("/dev/null", "w", stdout);
    std::freopen("/dev/null", "w", stderr);
    const std::string exe = Exe("cdpm_dyn"), c = Data("fast50m.yaml"), o = out.string();
    ::execl(exe.c_str(), exe.c_str(), c.c_str(), "--out", o.c_str(), static_cast<char*>(nullptr));
    ::_exit(127);
  }
  // The run has started once its stale outputs are gone (an event, not a time).
  int status = 0;
  bool exited = false;
  while (fs::exists(out / "summary.json") || fs::exists(out / "trajectory.csv")) {
    if (::waitpid(pid, &status, WNOHANG) == pid) {
      exited = true;
      break;
    }
    ::usleep(1000);
  }
  REQUIRE_FALSE(exited);
  REQUIRE(::kill(pid, SIGTERM) == 0);
  REQUIRE(::waitpid(pid, &status, 0) == pid);
  if (WIFEXITED(status)) {
    WARN("the run ended (status " << WEXITSTATUS(status) << ") before the signal arrived: inconclusive");
    return;
  }
  CHECK(WIFSIGNALED(status));
  CHECK(WTERMSIG(status) == SIGTERM);
  CHECK_FALSE(fs::exists(out / "summary.json"));
  CHECK_FALSE(fs::exists(out / "trajectory.csv"));
  CHECK(TmpFiles(out) == 0);
  CHECK(Slurp(out / "notes.txt") == "old");  // not an output of cdpm_dyn: untouched
}

TEST_CASE("cdpm_compare: output paths are checked before the diagnosis", "[apps]") {
  const cdpm::testing::TempDir tmp("fault_compare_paths");
  const std::string args = Data("fast4_model.yaml") + " --measured " + Data("yao_table5.csv");
  const std::string file = tmp.Write("a_file", "keep me");

  Run r = Exec("cdpm_compare", args + " --out " + file);  // --out naming a file
  INFO(r.out);
  CHECK(r.status == 2);
  CHECK_THAT(r.out, Contains("not a directory"));
  CHECK(r.out.find("baseline") == std::string::npos);  // nothing was diagnosed
  CHECK(Slurp(file) == "keep me");

  fs::create_directories(tmp.path / "d1" / "report.json");  // DIR/report.json a directory
  r = Exec("cdpm_compare", args + " --out " + (tmp.path / "d1").string());
  INFO(r.out);
  CHECK(r.status == 2);
  CHECK_THAT(r.out, Contains("report.json") && Contains("a directory"));

  fs::create_directories(tmp.path / "d2");  // --write-case naming a directory; the old report goes
  std::ofstream(tmp.path / "d2" / "report.json") << "an earlier report";
  r = Exec("cdpm_compare",
           args + " --write-case " + tmp.path.string() + " --out " + (tmp.path / "d2").string());
  INFO(r.out);
  CHECK(r.status == 2);
  CHECK_THAT(r.out, Contains("--write-case"));
  CHECK(r.out.find("baseline") == std::string::npos);
  CHECK_FALSE(fs::exists(tmp.path / "d2" / "report.json"));

  r = Exec("cdpm_compare", args + " --write-case " + (tmp.path / "missing" / "fit.yaml").string() +
                               " --out " + (tmp.path / "d2").string());
  CHECK(r.status == 2);
  CHECK_THAT(r.out, Contains("missing directory"));

  // A failure after the checks (an unknown candidate) leaves no report either.
  std::ofstream(tmp.path / "d2" / "report.json") << "an earlier report";
  r = Exec("cdpm_compare", args + " --candidates no_such --out " + (tmp.path / "d2").string());
  CHECK(r.status == 2);
  CHECK_FALSE(fs::exists(tmp.path / "d2" / "report.json"));

  // A complete run writes the report (and the fitted case) and nothing temporary.
  r = Exec("cdpm_compare", args + " --write-case " + (tmp.path / "fit.yaml").string() + " --out " +
                               (tmp.path / "d3").string());
  INFO(r.out);
  CHECK(r.status == 0);
  CHECK(fs::exists(tmp.path / "d3" / "report.json"));
  CHECK(fs::exists(tmp.path / "fit.yaml"));
  CHECK(TmpFiles(tmp.path / "d3") == 0);
  CHECK(TmpFiles(tmp.path) == 0);

  SmallTmpfs ro(tmp.path / "ro", "size=64k");
  if (!MakeReadOnly(ro)) {
    WARN("SKIPPED: no read-only directory can be made here");
  } else {
    r = Exec("cdpm_compare", Data("compare/point4.yaml") + " --modes --out " + ro.dir.string());
    INFO(r.out);
    CHECK(r.status == 2);
    CHECK_THAT(r.out, Contains("cannot be written"));
    CHECK(r.out.find("modes at") == std::string::npos);
    if (!ro.ok) fs::permissions(ro.dir, fs::perms::owner_all);
  }
}

TEST_CASE("cdpm_compare: --write-case failing on a full disk writes no report (exit 3)", "[apps]") {
  const cdpm::testing::TempDir tmp("fault_compare_full");
  SmallTmpfs disk(tmp.path / "disk", "size=16k");
  if (!disk.ok) {
    WARN("SKIPPED: cannot mount a small tmpfs here (needs root)");
    return;
  }
  disk.Fill();
  const Run r = Exec("cdpm_compare", Data("fast4_model.yaml") + " --measured " + Data("yao_table5.csv") +
                                         " --write-case " + (disk.dir / "fit.yaml").string() + " --out " +
                                         (tmp.path / "out").string());
  INFO(r.out);
  CHECK(r.status == 3);
  CHECK_THAT(r.out, Contains("No space left on device"));
  CHECK_FALSE(fs::exists(tmp.path / "out" / "report.json"));
  CHECK_FALSE(fs::exists(disk.dir / "fit.yaml"));
  CHECK(TmpFiles(disk.dir) == 0);
}

TEST_CASE("cdpm_compare: a measured column on a scale of 1e-300 stops with exit 2, never a verdict",
          "[apps]") {
  const cdpm::testing::TempDir tmp("fault_compare_scale");
  // point4_measured.csv with T1 (the fifth column) multiplied by 1e-300.
  std::ifstream in(Data("compare/point4_measured.csv"));
  std::string line, text;
  std::getline(in, line);
  text = line + "\n";
  while (std::getline(in, line)) {
    std::vector<std::string> cells;
    std::stringstream ss(line);
    std::string cell;
    while (std::getline(ss, cell, ',')) cells.push_back(cell);
    if (line.back() == ',') cells.push_back("");
    if (cells.size() > 4 && !cells[4].empty()) cells[4] = std::to_string(std::stod(cells[4])) + "e-300";
    for (size_t k = 0; k < cells.size(); ++k) text += (k ? "," : "") + cells[k];
    text += "\n";
  }
  const std::string measured = tmp.Write("scaled.csv", text);
  // The case's drive table is found relative to the case: run on the original case.
  const Run r = Exec("cdpm_compare", Data("compare/point4.yaml") + " --measured " + measured +
                                         " --no-modes --out " + (tmp.path / "out").string());
  INFO(r.out);
  CHECK(r.status == 2);
  CHECK_THAT(r.out, Contains("finite"));
  CHECK(r.out.find("verdict") == std::string::npos);
  CHECK_FALSE(fs::exists(tmp.path / "out" / "report.json"));
}

TEST_CASE("cdpm_workspace: --out a file exits 2, a full disk exits 3 with no summary.json", "[apps]") {
  const cdpm::testing::TempDir tmp("fault_workspace");
  const std::string file = tmp.Write("a_file", "keep me");
  const std::string args = Data("fast4.yaml") + " --samples 300 --cable-model straight --quiet --threads 1";
  Run r = Exec("cdpm_workspace", args + " --out " + file);
  INFO(r.out);
  CHECK(r.status == 2);
  CHECK_THAT(r.out, Contains("not a directory"));
  CHECK(Slurp(file) == "keep me");

  // Stale outputs of another run go, other files stay.
  const fs::path out = tmp.path / "out";
  fs::create_directories(out);
  for (const char* f : {"poses_catenary.csv", "summary.json", "notes.txt"}) std::ofstream(out / f) << "old";
  r = Exec("cdpm_workspace", args + " --out " + out.string());
  CHECK(r.status == 0);
  CHECK_FALSE(fs::exists(out / "poses_catenary.csv"));
  CHECK(fs::exists(out / "poses_straight.csv"));
  CHECK(Slurp(out / "summary.json") != "old");
  CHECK(Slurp(out / "notes.txt") == "old");

  SmallTmpfs disk(tmp.path / "disk", "size=16k");
  if (!disk.ok) {
    WARN("SKIPPED: cannot mount a small tmpfs here (needs root)");
    return;
  }
  r = Exec("cdpm_workspace", args + " --out " + disk.dir.string());
  INFO(r.out);
  CHECK(r.status == 3);
  CHECK_THAT(r.out, Contains("No space left on device"));
  CHECK_FALSE(fs::exists(disk.dir / "summary.json"));
  CHECK_FALSE(fs::exists(disk.dir / "poses_straight.csv"));
  CHECK(TmpFiles(disk.dir) == 0);
}
