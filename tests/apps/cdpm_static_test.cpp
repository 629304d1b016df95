// cdpm_static as a user runs it: exit status, JSON keys, the infeasible verdict, bad input.
#include <sys/wait.h>
#include <array>
#include <cstdio>
#include <cstdlib>
#include <memory>
#include <string>

#include <catch2/catch.hpp>

namespace {

struct Run {
  int status = -1;
  std::string out;  // stdout and stderr
};

Run Exec(const std::string& args) {
  Run r;
  const std::string cmd = std::string(CDPM_STATIC_EXE) + " " + args + " 2>&1";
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

}  // namespace

TEST_CASE("cdpm_static solves FAST 50 m and prints JSON with the contract keys", "[apps]") {
  const Run r = Exec(Data("fast50m.yaml") + " --json");
  INFO(r.out);
  CHECK(r.status == 0);
  for (const char* key :
       {"\"pose\"", "\"cables\"", "\"name\"", "\"chord\"", "\"unstretched_length\"", "\"tension_anchor\"",
        "\"tension_attachment\"", "\"stiffness\"", "\"feasible\":true"}) {
    CHECK_THAT(r.out, Catch::Matchers::Contains(key));
  }
  const Run t = Exec(Data("fast50m.yaml") + " --cable-model straight --pose 2,2,16,0.176,-0.174,3.120");
  CHECK(t.status == 0);
  CHECK_THAT(t.out, Catch::Matchers::Contains("eigenvalues"));
}

TEST_CASE("cdpm_static: the verbatim Table 3 case fails naming cables 1, 3 and 5", "[apps]") {
  const Run r = Exec(Data("fast50m_table3_verbatim.yaml"));
  CHECK(r.status == 1);
  CHECK_THAT(r.out, Catch::Matchers::Contains("1 (c1), 3 (c3), 5 (c5)"));
  CHECK_THAT(r.out, Catch::Matchers::Contains("feasible: no"));
}

TEST_CASE("cdpm_static: bad input exits 2 with a message naming the problem", "[apps]") {
  Run r = Exec(Data("fast50m.yaml") + " --pose 1,2");
  CHECK(r.status == 2);
  CHECK_THAT(r.out, Catch::Matchers::Contains("--pose"));
  r = Exec(Data("fast50m.yaml") + " --cable-model wobbly");
  CHECK(r.status == 2);
  CHECK_THAT(r.out, Catch::Matchers::Contains("straight, parabolic or catenary"));
  r = Exec(Data("does_not_exist.yaml"));
  CHECK(r.status == 2);
  CHECK_THAT(r.out, Catch::Matchers::Contains("does_not_exist.yaml"));
  // The value that was found is in the message (it said "expected one number in [0, 1]" only).
  r = Exec(Data("fast50m.yaml") + " --geometric 2");
  CHECK(r.status == 2);
  CHECK_THAT(r.out, Catch::Matchers::Contains("key '--geometric': expected one number in [0, 1]"));
  CHECK_THAT(r.out, Catch::Matchers::Contains("found '2'"));
  // An endless device is refused before it is read (reading it whole was a bad_alloc).
  r = Exec("/dev/zero");
  CHECK(r.status == 2);
  CHECK_THAT(r.out, Catch::Matchers::Contains("/dev/zero: expected a readable case file"));
  CHECK_THAT(r.out, Catch::Matchers::Contains("found a character device"));
}

TEST_CASE("cdpm_static says that its statics ignores a pulley", "[apps]") {
  const std::string dir = std::string(CDPM_BINARY_DIR) + "/cdpm_static_pulley";
  REQUIRE(std::system(("mkdir -p " + dir).c_str()) == 0);
  const std::string path = dir + "/pulley.yaml";
  // fast50m.yaml with a pulley on every cable (its drive is a pose path: no relative files).
  REQUIRE(std::system(("sed 's/^effects:$/effects:\\n  pulley: {radius: 0.1}/' " + Data("fast50m.yaml") +
                       " > " + path)
                          .c_str()) == 0);
  const Run r = Exec(path);
  INFO(r.out);
  CHECK(r.status == 0);
  CHECK_THAT(r.out, Catch::Matchers::Contains("effects.pulley is not modelled by the statics"));
  const Run plain = Exec(Data("fast50m.yaml"));
  CHECK_THAT(plain.out, !Catch::Matchers::Contains("pulley"));
}

TEST_CASE(
    "cdpm_static: very stiff cables give the rigid tensions and never feasible beside a non-finite number",
    "[apps]") {
  const std::string dir = std::string(CDPM_BINARY_DIR) + "/cdpm_static_stiff";
  REQUIRE(std::system(("mkdir -p " + dir).c_str()) == 0);
  // data/compare/point4.yaml (10 kg on four 3.6 m cables, EA 5e3 N) with EA replaced; the drive
  // table is copied beside it.
  auto with_ea = [&](const std::string& ea) {
    const std::string path = dir + "/point4_" + ea + ".yaml";
    const std::string cmd = "sed 's/EA: 5.0e3/EA: " + ea + "/' " + Data("compare/point4.yaml") + " > " +
                            path + " && cp " + Data("compare/point4_lengths.csv") + " " + dir + "/";
    REQUIRE(std::system(cmd.c_str()) == 0);
    return path;
  };
  for (const std::string ea : {"1e17", "1e18", "1e308"}) {
    for (const std::string model : {"straight", "catenary"}) {
      const Run r = Exec(with_ea(ea) + " --cable-model " + model + " --json");
      INFO("EA " << ea << " " << model << "\n" << r.out);
      CHECK(r.status == 0);
      CHECK_THAT(r.out, Catch::Matchers::Contains("\"feasible\":true"));
      CHECK_THAT(r.out, !Catch::Matchers::Contains("null"));
      // The rigid straight tensions 31.97 / 30.69 / 26.98 / 28.20 N (before: 37.5 / 24.8 / 36.4 /
      // 24.4 N at 1e17, zero from 1e18); the catenary's attachment tensions 32.80 / 31.44 / 27.46 /
      // 28.77 N.
      CHECK_THAT(r.out, Catch::Matchers::Contains(model == "straight" ? "\"tension_attachment\":31.96950514"
                                                                      : "\"tension_attachment\":32.7951"));
    }
  }
  // EA at the top of the double range: the stiffness overflows, which is a solver failure.
  const Run inf = Exec(with_ea("1.79e308") + " --cable-model straight --json");
  INFO(inf.out);
  CHECK(inf.status == 1);
  CHECK_THAT(inf.out, Catch::Matchers::Contains("\"feasible\":false"));
  CHECK_THAT(inf.out, Catch::Matchers::Contains("not finite"));
}

TEST_CASE("cdpm_static: a cable strained beyond its limit is infeasible (exit 1), as cdpm_dyn refuses it",
          "[apps]") {
  const std::string dir = std::string(CDPM_BINARY_DIR) + "/cdpm_static_strain";
  REQUIRE(std::system(("mkdir -p " + dir).c_str()) == 0);
  const std::string path = dir + "/soft.yaml";
  REQUIRE(std::system(("sed 's/EA: 5.0e3/EA: 1/' " + Data("compare/point4.yaml") + " > " + path + " && cp " +
                       Data("compare/point4_lengths.csv") + " " + dir + "/")
                          .c_str()) == 0);
  for (const std::string model : {"straight", "catenary"}) {
    const Run r = Exec(path + " --cable-model " + model);
    INFO(r.out);
    CHECK(r.status == 1);
    CHECK_THAT(r.out, Catch::Matchers::Contains("feasible: no"));
  }
  const Run r = Exec(path + " --json");
  CHECK_THAT(r.out, Catch::Matchers::Contains("\"status\":\"over strained\""));
  CHECK_THAT(r.out, Catch::Matchers::Contains("\"over_strained\":[\"c1\",\"c2\",\"c3\",\"c4\"]"));
  CHECK_THAT(r.out, Catch::Matchers::Contains("strain 32 > limit 0.1"));
}
