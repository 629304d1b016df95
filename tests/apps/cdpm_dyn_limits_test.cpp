// cdpm_dyn's exit code for sizes: more output samples than the documented limit is bad input
// (exit 2, naming the key), checked before anything is allocated.
#include <sys/wait.h>
#include <unistd.h>
#include <array>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>

#include <catch2/catch.hpp>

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
      std::filesystem::temp_directory_path() / ("cdpm_dyn_limits_" + name + "_" + std::to_string(::getpid()));
  std::filesystem::remove_all(p);
  std::filesystem::create_directories(p);
  return p.string();
}

}  // namespace

TEST_CASE("cdpm_dyn: too many output samples exit 2 naming simulation.output_dt (no crash)", "[apps]") {
  // Regression: --t-end 1e300 and 9223372036854775807 crashed with SIGSEGV.
  const std::string out = Scratch("samples");
  for (const char* t_end : {"1e300", "9223372036854775807"}) {
    const Run r = Exec(Data("compare/point4.yaml") + " --t-end " + t_end + " --out " + out);
    INFO(r.out);
    CHECK(r.status == 2);
    CHECK_THAT(r.out, Catch::Matchers::Contains("simulation.output_dt"));
  }
  // The same through the case file.
  std::ifstream in(Data("compare/point4.yaml"));
  std::string yaml((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  const auto at = yaml.find("output_dt: 0.01");
  REQUIRE(at != std::string::npos);
  yaml.replace(at, 15, "output_dt: 1e-300");
  const auto lengths = yaml.find("lengths: point4_lengths.csv");
  REQUIRE(lengths != std::string::npos);
  yaml.replace(lengths + 9, 18, Data("compare/point4_lengths.csv"));
  const std::string path = out + "/tiny_dt.yaml";
  std::ofstream(path) << yaml;
  const Run r = Exec(path + " --out " + out);
  INFO(r.out);
  CHECK(r.status == 2);
  CHECK_THAT(r.out, Catch::Matchers::Contains("simulation.output_dt"));
  std::filesystem::remove_all(out);
}
