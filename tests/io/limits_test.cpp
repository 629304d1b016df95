// Ranges and size limits of the readers (cdpm/core/limits.hpp, docs/limits.md): every setting a
// user controls is range-checked and every size bounded before anything of that size is
// allocated, and each message names the key or column, what was expected and what was found.
#include <sys/stat.h>

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>

#include <catch2/catch.hpp>

#include "cdpm/compare/dynamic_compare.hpp"
#include "cdpm/compare/static_compare.hpp"
#include "cdpm/core/error.hpp"
#include "cdpm/core/limits.hpp"
#include "cdpm/dynamics/sensor.hpp"
#include "cdpm/io/case_reader.hpp"
#include "cdpm/io/csv.hpp"
#include "test_support.hpp"

namespace {

using Catch::Matchers::Contains;
using cdpm::testing::TempDir;

const std::string kCase = R"(format: cdpm-case/1
end_effector:
  type: point_mass
  mass: 1.0
  pose: [0, 0.5, 0]
cable_types:
  rope: {EA: 6.5e4, rho: 0.2}
cables:
  - {name: AB, type: rope, anchor: [-1, 1, 0]}
  - {name: BC, type: rope, anchor: [2, 1, 0]}
discretization:
  nodes: 11
simulation:
  t_end: 1.0
  rtol: 1.0e-6
  atol: 1.0e-9
)";

std::string Replace(const std::string& text, const std::string& from, const std::string& to) {
  const std::size_t at = text.find(from);
  REQUIRE(at != std::string::npos);
  return text.substr(0, at) + to + text.substr(at + from.size());
}

cdpm::Case Parse(const std::string& text) { return cdpm::ParseCase(text, "c.yaml", "."); }

/// The message of the error `text` raises (empty when it parses).
std::string ErrorOf(const std::string& text) {
  try {
    Parse(text);
  } catch (const cdpm::Error& e) {
    return e.what();
  }
  return "";
}

}  // namespace

TEST_CASE("numerical settings of a case outside their documented range are errors", "[io]") {
  CHECK_NOTHROW(Parse(kCase));
  struct Bad {
    const char* from;
    const char* to;
    const char* key;
    const char* found;
  };
  for (const Bad& b : {
           Bad{"rtol: 1.0e-6", "rtol: 1", "simulation.rtol", "found 1"},
           Bad{"rtol: 1.0e-6", "rtol: 0.05", "simulation.rtol", "found 0.05"},
           Bad{"rtol: 1.0e-6", "rtol: 1e-15", "simulation.rtol", "found 1e-15"},
           Bad{"rtol: 1.0e-6", "rtol: -1", "simulation.rtol", "found -1"},
           Bad{"atol: 1.0e-9", "atol: 1", "simulation.atol", "found 1"},
           Bad{"atol: 1.0e-9", "atol: 0", "simulation.atol", "found 0"},
           Bad{"rho: 0.2", "rho: 0", "cable_types.rope.rho", "found 0"},
           Bad{"nodes: 11", "nodes: 100001", "discretization.nodes", "found 100001"},
       }) {
    INFO(b.to);
    const std::string message = ErrorOf(Replace(kCase, b.from, b.to));
    CHECK_THAT(message, Contains(std::string("key '") + b.key + "'"));
    CHECK_THAT(message, Contains(b.found));
    CHECK_THAT(message, Contains("expected"));
  }
  // The ends of the ranges are inside them.
  CHECK_NOTHROW(Parse(Replace(kCase, "rtol: 1.0e-6", "rtol: 1e-2")));
  CHECK_NOTHROW(Parse(Replace(kCase, "rtol: 1.0e-6", "rtol: 1e-14")));
  CHECK_NOTHROW(Parse(Replace(kCase, "nodes: 11", "nodes: 100000")));
  CHECK_THAT(ErrorOf(Replace(kCase, "rtol: 1.0e-6", "rtol: 1")), Contains("in [1e-14, 0.01]"));
}

TEST_CASE("the nodes over all cables and the number of cables are bounded", "[io]") {
  // 3 cables of 100000 nodes: each is allowed, the sum is not.
  std::string text = Replace(kCase, "  - {name: BC, type: rope, anchor: [2, 1, 0]}\n",
                             "  - {name: BC, type: rope, anchor: [2, 1, 0]}\n"
                             "  - {name: CD, type: rope, anchor: [0, 2, 0]}\n");
  text = Replace(text, "nodes: 11", "nodes: 100000");
  const std::string message = ErrorOf(text);
  CHECK_THAT(message, Contains("key 'cables[2].nodes'"));
  CHECK_THAT(message, Contains("at most 200000 nodes over all cables"));
  CHECK_THAT(message, Contains("found 300000"));

  std::string many = kCase.substr(0, kCase.find("cables:\n")) + "cables:\n";
  for (int j = 0; j <= cdpm::limits::kMaxCables; ++j) {
    many += "  - {type: rope, anchor: [" + std::to_string(j + 1) + ", 1, 0]}\n";
  }
  many += "discretization:\n  nodes: 3\n";
  const std::string m2 = ErrorOf(many);
  CHECK_THAT(m2, Contains("key 'cables'"));
  CHECK_THAT(m2, Contains("at most 1000 cables"));
  CHECK_THAT(m2, Contains("found 1001"));
}

TEST_CASE("a pose path longer than the documented span is an error before any statics", "[io]") {
  const std::string text = kCase +
                           "drive:\n  pose_path:\n    waypoints:\n      - [0, [0, 0.5, 0]]\n"
                           "      - [1.0e7, [0, 0.6, 0]]\n";
  const std::string message = ErrorOf(text);
  CHECK_THAT(message, Contains("key 'drive.pose_path.waypoints[1]'"));
  CHECK_THAT(message, Contains("at most 20000 s"));
  CHECK_THAT(message, Contains("found 10000000 s"));
}

TEST_CASE("workspace samples and the sweep grid are bounded", "[io]") {
  const std::string ws =
      kCase + "workspace:\n  region: {type: box, center: [0, 0.5, 0], size: [0.1, 0.1, 0.1]}\n";
  CHECK_NOTHROW(Parse(ws));
  std::string message = ErrorOf(ws + "  samples: 9223372036854775807\n");
  CHECK_THAT(message, Contains("key 'workspace.samples'"));
  CHECK_THAT(message, Contains("found 9223372036854775807"));
  // 10000 x 10000 designs: each axis is allowed, the grid is not.
  message = ErrorOf(ws +
                    "  sweep:\n    mass: {from: 1, to: 2, steps: 10000}\n"
                    "    cable_diameter: {from: 0.001, to: 0.002, steps: 10000}\n");
  CHECK_THAT(message, Contains("key 'workspace.sweep'"));
  CHECK_THAT(message, Contains("at most 10000 designs"));
  CHECK_THAT(message, Contains("found 10000 x 10000"));
}

TEST_CASE("case files: size cap, no directories or devices, no NUL bytes, nesting named", "[io]") {
  const TempDir dir("limits_files");
  // A directory as the case.
  std::string message;
  try {
    cdpm::LoadCase(dir.path.string());
  } catch (const cdpm::Error& e) {
    message = e.what();
  }
  CHECK_THAT(message, Contains("expected a readable case file"));
  CHECK_THAT(message, Contains("found a directory"));
  // A device that never ends (read whole, this was a bad_alloc).
  message.clear();
  try {
    cdpm::LoadCase("/dev/zero");
  } catch (const cdpm::Error& e) {
    message = e.what();
  }
  CHECK_THAT(message, Contains("found a character device"));
  // A file above the cap: refused before it is read.
  const std::string big = dir.Write("big.yaml", kCase + std::string(cdpm::limits::kMaxCaseFileBytes, '#'));
  message.clear();
  try {
    cdpm::LoadCase(big);
  } catch (const cdpm::Error& e) {
    message = e.what();
  }
  CHECK_THAT(message, Contains("a case file of at most 4 MiB"));
  // A pipe is read up to the cap.
  const std::string fifo = (dir.path / "pipe.yaml").string();
  REQUIRE(::mkfifo(fifo.c_str(), 0600) == 0);
  const std::string cmd = "cat '" + dir.Write("ok.yaml", kCase) + "' > '" + fifo + "' &";
  REQUIRE(std::system(cmd.c_str()) == 0);
  CHECK(cdpm::LoadCase(fifo).num_cables() == 2);

  // A NUL byte: named with its line, not as yaml-cpp's "unknown escape character".
  message = ErrorOf(Replace(kCase, "mass: 1.0", std::string("mass: \"1\0j\"", 11)));
  CHECK_THAT(message, Contains("c.yaml:4:"));
  CHECK_THAT(message, Contains("expected text without NUL bytes"));
  CHECK_THAT(message, Contains("found a NUL byte at column 11"));
  // Nesting deeper than yaml-cpp's guard: named as such, not "found bad file".
  message = ErrorOf(kCase + "name: " + std::string(1000, '[') + std::string(1000, ']') + "\n");
  CHECK_THAT(message, Contains("levels deep"));
  CHECK_THAT(message, !Contains("bad file"));
  // An empty file.
  CHECK_THAT(ErrorOf(""), Contains("found an empty file"));
  CHECK_THAT(ErrorOf("# only a comment\n"), Contains("found an empty file"));
  // A stray comma where a document starts: yaml-cpp 0.7's LoadAll looped for ever on it (found by
  // tests/fuzz/fuzz_case: a case file whose "gravity" key had become ",\xffavity").
  for (const char* text : {",\n", "---\n,\n", "# c\n  ,\n", "- 1\n,\n",
                           ",\xff"
                           "avity: [0, 0, -9.8]\n"}) {
    INFO(text);
    message = ErrorOf(text);
    CHECK_THAT(message, Contains("expected valid YAML"));
    CHECK_THAT(message, Contains("found a token that starts no YAML node"));
  }
  // Two documents are still named as such, with the line of the second.
  CHECK_THAT(ErrorOf(kCase + "---\nname: x\n"), Contains("c.yaml:17: expected one YAML document"));
}

TEST_CASE("CSV tables: size limits before allocation, NUL bytes, whole-column errors with a line", "[io]") {
  // More rows than the limit: refused from the count of lines, before the table is made.
  std::string rows = "t,L1\n";
  rows.reserve(2 * (cdpm::limits::kMaxCsvRows + 2) + 8);
  for (long k = 0; k < cdpm::limits::kMaxCsvRows + 1; ++k) rows += "1\n";
  std::string message;
  try {
    cdpm::ParseCsv(rows, "rows.csv");
  } catch (const cdpm::Error& e) {
    message = e.what();
  }
  CHECK_THAT(message, Contains("at most 2000000 rows"));
  // More columns than the limit.
  std::string cols = "a0";
  for (long k = 1; k <= cdpm::limits::kMaxCsvColumns; ++k) cols += ",a" + std::to_string(k);
  message.clear();
  try {
    cdpm::ParseCsv(cols + "\n", "cols.csv");
  } catch (const cdpm::Error& e) {
    message = e.what();
  }
  CHECK_THAT(message, Contains("cols.csv:1:"));
  CHECK_THAT(message, Contains("at most 10000 columns"));
  CHECK_THAT(message, Contains("found 10001 columns"));
  // A NUL byte.
  message.clear();
  try {
    cdpm::ParseCsv(std::string("t,L1\n0,1\n1,\0"
                               "2\n",
                               14),
                   "nul.csv");
  } catch (const cdpm::Error& e) {
    message = e.what();
  }
  CHECK_THAT(message, Contains("nul.csv:3:"));
  CHECK_THAT(message, Contains("found a NUL byte at column 3"));
  // A length table with one row: the whole table, named at its header line.
  message.clear();
  try {
    cdpm::LengthTableFromCsv(cdpm::ParseCsv("t,L1\n0,1\n", "one.csv"), 1);
  } catch (const cdpm::Error& e) {
    message = e.what();
  }
  CHECK_THAT(message, Contains("one.csv:1:"));
  CHECK_THAT(message, Contains("found 1 row"));
}

TEST_CASE("measurement tables: whole-column errors name the line, sizes are bounded", "[io]") {
  const cdpm::Case c = Parse(kCase);
  auto error_of = [&](const std::string& csv, bool dynamic) {
    try {
      const cdpm::CsvTable t = cdpm::ParseCsv(csv, "m.csv");
      if (dynamic) {
        const cdpm::DynamicTable d = cdpm::DynamicTableFromCsv(t, c);
        cdpm::DynamicNoise(d, {});
      } else {
        cdpm::StaticTableFromCsv(t, c);
      }
    } catch (const cdpm::Error& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  // Too few samples: at the header line, naming the column t.
  std::string message = error_of("t,x\n0,1\n0.1,2\n0.2,3\n", true);
  CHECK_THAT(message, Contains("m.csv:1: key 't'"));
  CHECK_THAT(message, Contains("at least 4 samples"));
  // A channel without noise: at the header line, naming the column and the rows.
  message = error_of("t,x\n0,1\n0.1,1\n0.2,1\n0.3,1\n0.4,1\n0.5,1\n0.6,1\n0.7,1\n", true);
  CHECK_THAT(message, Contains("m.csv:1: key 'x'"));
  CHECK_THAT(message, Contains("lines 2-9"));
  // Too few runs of samples to estimate the noise.
  message = error_of("t,x\n0,1\n0.1,2\n0.2,1\n0.3,5\n0.4,1\n", true);
  CHECK_THAT(message, Contains("m.csv:1: key 'x'"));
  CHECK_THAT(message, Contains("found 2 such runs in lines 2-6"));
  // Times 1e-9 s apart up to 1 s: a billion model outputs, refused before any run.
  std::string fine = "t,x\n";
  for (int k = 0; k < 10; ++k) {
    char row[64];
    std::snprintf(row, sizeof row, "%.17g,%d\n", k * 1e-9, k % 3);
    fine += row;
  }
  fine += "1.0,1\n";
  message = error_of(fine, true);
  CHECK_THAT(message, Contains("key 't'"));
  CHECK_THAT(message, Contains("at most 1000000 model output samples"));
  // A static channel with too few values for its noise estimate: at the header line.
  try {
    const cdpm::StaticTable st =
        cdpm::StaticTableFromCsv(cdpm::ParseCsv("x,y,z,T1\n0,0.5,0,1\n0,0.6,0,\n", "s.csv"), c);
    cdpm::ChannelNoise(st, {});
    message.clear();
  } catch (const cdpm::Error& e) {
    message = e.what();
  }
  CHECK_THAT(message, Contains("s.csv:1: key 'T1'"));
  CHECK_THAT(message, Contains("found 1 in lines 2-3"));
  // A static table with more rows than the limit.
  std::string rows = "x,y,z,T1\n";
  for (long k = 0; k <= cdpm::limits::kMaxStaticTableRows; ++k) rows += "0,0.5,0,1\n";
  message = error_of(rows, false);
  CHECK_THAT(message, Contains("at most 10000 rows"));
  CHECK_THAT(message, Contains("found 10001 rows"));
  // A cable number of any length is a column name, not an integer overflow (fuzz_measurements
  // found "T3000000000" overflowing the parser's int under UBSan).
  for (const char* name : {"T3000000000", "P99999999999999999999999", "L3000000000"}) {
    message = error_of(std::string("t,") + name + "\n0,1\n0.1,2\n0.2,1\n0.3,5\n0.4,1\n", true);
    CHECK_THAT(message, Contains(std::string("key '") + name + "'"));
  }
  CHECK(cdpm::CableColumnIndex("T3000000000", 'T', 4) == 0);
  CHECK(cdpm::CableColumnIndex("T04", 'T', 4) == 0);
  CHECK(cdpm::CableColumnIndex("T4", 'T', 4) == 4);
  CHECK(cdpm::CableColumnIndex("T5", 'T', 4) == 0);
  CHECK(cdpm::CableColumnIndex("P1", 'T', 4) == 0);
}
