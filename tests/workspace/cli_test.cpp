// cdpm_workspace as a user runs it: the outputs and their keys, identical files for 1 and 2
// threads and for 1 and 2 MPI ranks (when built with MPI), no temporary file left behind,
// exit status 2 with a message naming the problem for bad input.
#ifdef CDPM_WORKSPACE_EXE
#include <sys/wait.h>

#include <algorithm>
#include <array>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include <catch2/catch.hpp>

#include "test_support.hpp"

namespace {

namespace fs = std::filesystem;
using Catch::Matchers::Contains;

struct Run {
  int status = -1;
  std::string out;  // stdout and stderr
};

Run Exec(const std::string& command) {
  Run r;
  FILE* p = popen((command + " 2>&1").c_str(), "r");
  REQUIRE(p != nullptr);
  std::array<char, 4096> buf{};
  std::size_t got;
  while ((got = fread(buf.data(), 1, buf.size(), p)) > 0) r.out.append(buf.data(), got);
  const int st = pclose(p);
  r.status = WIFEXITED(st) ? WEXITSTATUS(st) : -1;
  return r;
}

Run Workspace(const std::string& args) { return Exec(std::string(CDPM_WORKSPACE_EXE) + " " + args); }

std::string Data(const std::string& name) { return std::string(CDPM_DATA_DIR) + "/" + name; }

std::string Slurp(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

const char* const kFiles[] = {"summary.json", "designs.csv", "poses_straight.csv", "poses_catenary.csv"};

void RequireSameFiles(const fs::path& a, const fs::path& b) {
  for (const char* f : kFiles) {
    INFO(f);
    REQUIRE(fs::exists(a / f));
    REQUIRE(fs::exists(b / f));
    CHECK(Slurp(a / f) == Slurp(b / f));
  }
}

const std::string kArgs = " --samples 300 --cable-model straight,catenary --sweep diameter=580 --quiet";

}  // namespace

TEST_CASE("cdpm_workspace writes the outputs, identical for 1 and 2 threads", "[workspace]") {
  const cdpm::testing::TempDir dir("cdpm_workspace_cli");
  const Run one = Workspace(Data("fast4.yaml") + kArgs + " --threads 1 --out " + (dir.path / "t1").string());
  INFO(one.out);
  REQUIRE(one.status == 0);
  const Run two = Workspace(Data("fast4.yaml") + kArgs + " --threads 2 --out " + (dir.path / "t2").string());
  REQUIRE(two.status == 0);
  RequireSameFiles(dir.path / "t1", dir.path / "t2");
  const std::string summary = Slurp(dir.path / "t1" / "summary.json");
  for (const char* key :
       {"\"samples\":300", "\"feasible_fraction\":", "\"criteria_fraction\":", "\"max_eta\":",
        "\"max_tension\":", "\"min_stiffness\":", "\"designs\":", "\"models\":", "\"catenary\":"}) {
    CHECK_THAT(summary, Contains(key));
  }
  const std::string designs = Slurp(dir.path / "t1" / "designs.csv");
  CHECK_THAT(designs,
             Contains("design,model,nominal,diameter,samples,feasible_fraction,criteria_fraction,max_eta"));
  CHECK(std::count(designs.begin(), designs.end(), '\n') == 1 + 2 + 2);  // header, 2 nominal, 2 swept
  const std::string poses = Slurp(dir.path / "t1" / "poses_catenary.csv");
  CHECK(poses.rfind(
            "index,x,y,z,radius,status,feasible,T1,T2,T3,T4,tension_min,tension_max,tension_peak,eta,", 0) ==
        0);
  CHECK(std::count(poses.begin(), poses.end(), '\n') == 301);
  for (const auto& e : fs::directory_iterator(dir.path / "t1")) CHECK(e.path().extension() != ".tmp");
  // The plain summary on stdout, and no progress bar when stderr is not a terminal.
  const Run shown = Workspace(Data("fast4.yaml") + " --samples 200 --out " + (dir.path / "t3").string());
  CHECK(shown.status == 0);
  CHECK_THAT(shown.out, Contains("max eta"));
  CHECK_THAT(shown.out, Contains("parabolic"));  // fast4.yaml's own cable model
  CHECK(shown.out.find('\r') == std::string::npos);
}

TEST_CASE("cdpm_workspace: identical files on 1 and 2 MPI ranks", "[workspace]") {
  const Run info = Workspace("--build-info");
  REQUIRE(info.status == 0);
  if (info.out.find("mpi: yes") == std::string::npos) {
    CDPM_SKIP(
        "cdpm_workspace was built without MPI (CDPM_WITH_MPI=OFF or no MPI found): the 2-rank comparison");
  }
  const std::size_t at = info.out.find("mpiexec: ");
  REQUIRE(at != std::string::npos);
  const std::string mpiexec = info.out.substr(at + 9, info.out.find('\n', at) - at - 9);
  const cdpm::testing::TempDir dir("cdpm_workspace_mpi");
  const Run serial =
      Workspace(Data("fast4.yaml") + kArgs + " --threads 1 --out " + (dir.path / "r1").string());
  REQUIRE(serial.status == 0);
  // Containers often run tests as root, which OpenMPI refuses without these; leak checking of
  // an instrumented build would report OpenMPI's own allocations.
  const std::string env =
      "OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1 OMPI_MCA_rmaps_base_oversubscribe=1 "
      "ASAN_OPTIONS=detect_leaks=0 ";
  const Run ranks = Exec(env + mpiexec + " -np 2 " + CDPM_WORKSPACE_EXE + " " + Data("fast4.yaml") + kArgs +
                         " --threads 1 --out " + (dir.path / "r2").string());
  INFO(ranks.out);
  REQUIRE(ranks.status == 0);
  RequireSameFiles(dir.path / "r1", dir.path / "r2");
}

TEST_CASE("cdpm_workspace: bad input exits 2 naming the problem", "[workspace]") {
  const cdpm::testing::TempDir dir("cdpm_workspace_bad");
  const std::string out = " --out " + (dir.path / "o").string();
  Run r = Workspace(Data("fast4.yaml"));
  CHECK(r.status == 2);
  CHECK_THAT(r.out, Contains("--out"));
  r = Workspace(Data("fast4.yaml") + " --samples 0" + out);
  CHECK(r.status == 2);
  CHECK_THAT(r.out, Contains("--samples"));
  r = Workspace(Data("fast4.yaml") + " --cable-model straight,wobbly" + out);
  CHECK(r.status == 2);
  CHECK_THAT(r.out, Contains("workspace.cable_model[1]"));
  CHECK_THAT(r.out, Contains("wobbly"));
  r = Workspace(Data("fast4.yaml") + " --sweep diameter=600:700" + out);
  CHECK(r.status == 2);
  CHECK_THAT(r.out, Contains("--sweep"));
  r = Workspace(Data("fast4.yaml") + " --sweep towers=4" + out);
  CHECK(r.status == 2);
  CHECK_THAT(r.out, Contains("workspace.sweep.towers"));
  r = Workspace(Data("fast50m.yaml") + out);  // no workspace section
  CHECK(r.status == 2);
  CHECK_THAT(r.out, Contains("workspace"));
  r = Workspace(Data("no_such_case.yaml") + out);
  CHECK(r.status == 2);
  CHECK_THAT(r.out, Contains("no_such_case.yaml"));
  r = Workspace(Data("fast4.yaml") + " --frobnicate" + out);
  CHECK(r.status == 2);
  CHECK_THAT(r.out, Contains("--frobnicate"));
  CHECK_FALSE(fs::exists(dir.path / "o" / "summary.json"));
}

TEST_CASE("cdpm_workspace: sizes and counts are parsed in full and bounded", "[workspace]") {
  const cdpm::testing::TempDir dir("cdpm_workspace_limits");
  const std::string out = " --out " + (dir.path / "o").string();
  struct Bad {
    const char* args;
    const char* expected;
    const char* found;
  };
  // Each of these was accepted: samples to 2^63 - 1, a 1e5 x 1e5 sweep, threads wrapping to 1,
  // an empty model list falling back to the case's model.
  for (const Bad& b : {
           Bad{"--samples 9223372036854775807", "key '--samples': expected an integer in [1, 100000000]",
               "found '9223372036854775807'"},
           Bad{"--sweep diameter=500:700:100000", "key '--sweep': expected an integer in [2, 10000]",
               "found '100000'"},
           Bad{"--sweep mass=1:2:10000 --sweep cable_diameter=0.03:0.04:10000",
               "key '--sweep': expected at most 10000 designs", "found 10000 x 10000"},
           Bad{"--threads 4294967297", "key '--threads': expected an integer in [1, 4096]",
               "found '4294967297'"},
           Bad{"--cable-model ''", "key '--cable-model': expected a comma-separated list of straight",
               "found ''"},
           Bad{"--cable-model straight,", "key '--cable-model'", "found 'straight,'"},
       }) {
    const Run r = Workspace(Data("fast4.yaml") + " " + b.args + out);
    INFO(b.args << ": " << r.out);
    CHECK(r.status == 2);
    CHECK_THAT(r.out, Contains(b.expected));
    CHECK_THAT(r.out, Contains(b.found));
  }
  CHECK_FALSE(fs::exists(dir.path / "o" / "summary.json"));
}

#endif  // CDPM_WORKSPACE_EXE
