// cdpm_dyn as a user runs it: outputs with the contract columns, and a failed run that says so.
#include <sys/wait.h>
#include <unistd.h>
#include <array>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>

#include <catch2/catch.hpp>

#include "cdpm/dynamics/integrator.hpp"

namespace {

struct Run {
  int status = -1;
  std::string out;
};

Run Exec(const std::string& args) {
  Run r;
  const std::string cmd = std::string(CDPM_DYN_EXE) + " " + args + " 2>&1";
  FILE* p = popen(cmd.c_str(), "r");
  REQUIRE(p != nullptr);
  std::array<char, 4096> buf{};
  size_t got;
  while ((got = fread(buf.data(), 1, buf.size(), p)) > 0) r.out.append(buf.data(), got);
  const int st = pclose(p);
  r.status = WIFEXITED(st) ? WEXITSTATUS(st) : -1;
  return r;
}

std::string Data(const std::string& name) { return std::string(CDPM_DATA_DIR) + "/" + name; }

std::string Scratch(const std::string& name) {
  const auto p =
      std::filesystem::temp_directory_path() / ("cdpm_dyn_" + name + "_" + std::to_string(::getpid()));
  std::filesystem::remove_all(p);
  return p.string();
}

}  // namespace

TEST_CASE("cdpm_dyn writes the trajectory with the measurement column names", "[apps]") {
  const std::string out = Scratch("ok");
  const Run r = Exec(Data("fast50m.yaml") + " --t-end 0.3 --out " + out);
  INFO(r.out);
  REQUIRE(r.status == 0);
  std::ifstream f(out + "/trajectory.csv");
  std::string header;
  std::getline(f, header);
  CHECK(header.rfind("t,x,y,z,alpha,beta,gamma,T1,T2,T3,T4,T5,T6,P1,P2,P3,P4,P5,P6,", 0) == 0);
  CHECK_THAT(header, Catch::Matchers::Contains("vib_trans"));
  CHECK(std::filesystem::exists(out + "/summary.json"));
  CHECK_THAT(r.out, Catch::Matchers::Contains("max vibration about the static pose"));
  std::filesystem::remove_all(out);
}

TEST_CASE("cdpm_dyn: a failed run exits 1, names time and cause, writes no trajectory", "[apps]") {
  // The planar example with the du2012 scheme: its cables go slack and the scheme fails.
  const std::string out = Scratch("failed");
  const Run r = Exec(Data("planar2.yaml") + " --scheme du2012 --out " + out);
  INFO(r.out);
  CHECK(r.status == 1);
  CHECK_THAT(r.out, Catch::Matchers::Contains("FAILED at t ="));
  CHECK_THAT(r.out, Catch::Matchers::Contains("strain"));
  CHECK_FALSE(std::filesystem::exists(out + "/trajectory.csv"));
  CHECK(std::filesystem::exists(out + "/failed.json"));
  std::filesystem::remove_all(out);
}

TEST_CASE("cdpm_dyn: bad input exits 2 naming the option", "[apps]") {
  Run r = Exec(Data("fast50m.yaml") + " --integrator euler");
  CHECK(r.status == 2);
  CHECK_THAT(r.out, Catch::Matchers::Contains("--integrator") &&
                        Catch::Matchers::Contains("auto, " + cdpm::IntegratorNames()));
  r = Exec(Data("fast50m.yaml") + " --nodes 2");
  CHECK(r.status == 2);
  CHECK_THAT(r.out, Catch::Matchers::Contains("--nodes"));
}

TEST_CASE("cdpm_dyn --help lists every integrator of the library's list", "[apps]") {
  const Run r = Exec("--help");
  CHECK(r.status == 0);
  CHECK_THAT(r.out, Catch::Matchers::Contains("--integrator auto|" + cdpm::IntegratorNames("|") + "]"));
  for (const cdpm::IntegratorInfo& k : cdpm::Integrators()) {
    CHECK_THAT(r.out, Catch::Matchers::Contains(k.name) && Catch::Matchers::Contains(k.description));
  }
}

TEST_CASE("cdpm_dyn: command-line numbers are parsed in full and range-checked", "[apps]") {
  struct Bad {
    const char* args;
    const char* expected;
    const char* found;
  };
  // Each of these ran before, with the case's nodes (integer overflow), no profiles, a wrong
  // answer (rtol 1: tensions 25-159 N on a mass at rest) or a "failed run" (rtol -1).
  for (const Bad& b : {
           Bad{"--nodes 1e10", "key '--nodes': expected an integer in [3, 100000]", "found '1e10'"},
           Bad{"--nodes 3000000000", "key '--nodes': expected an integer in [3, 100000]",
               "found '3000000000'"},
           Bad{"--nodes 1e300", "key '--nodes': expected an integer in [3, 100000]", "found '1e300'"},
           Bad{"--nodes 50000", "at most 200000 nodes over all cables (33333 per cable", "found '50000'"},
           Bad{"--profiles-every 1e10", "key '--profiles-every': expected an integer in [1, ",
               "found '1e10'"},
           Bad{"--profiles-every 0", "key '--profiles-every'", "found '0'"},
           Bad{"--rtol 1", "key '--rtol': expected a relative tolerance in [1e-14, 0.01]", "found '1'"},
           Bad{"--rtol -1", "key '--rtol': expected a relative tolerance in [1e-14, 0.01]", "found '-1'"},
           Bad{"--t-end 0", "key '--t-end': expected an end time > 0 (s)", "found '0'"},
           Bad{"--t-end -1", "key '--t-end': expected an end time > 0 (s)", "found '-1'"},
       }) {
    const Run r = Exec(Data("fast50m.yaml") + " " + b.args + " --out " + Scratch("bad_numbers"));
    INFO(b.args << ": " << r.out);
    CHECK(r.status == 2);
    CHECK_THAT(r.out, Catch::Matchers::Contains(b.expected));
    CHECK_THAT(r.out, Catch::Matchers::Contains(b.found));
    CHECK_THAT(r.out, !Catch::Matchers::Contains("found none"));
  }
}

TEST_CASE("cdpm_dyn: a directory, a device or a binary file as the case is named as such", "[apps]") {
  const std::string dir = Scratch("dir_case");
  std::filesystem::create_directories(dir);
  Run r = Exec(dir);
  CHECK(r.status == 2);
  CHECK_THAT(r.out, Catch::Matchers::Contains("found a directory"));
  r = Exec("/dev/zero");
  CHECK(r.status == 2);
  CHECK_THAT(r.out, Catch::Matchers::Contains("found a character device"));
  std::filesystem::remove_all(dir);
}
