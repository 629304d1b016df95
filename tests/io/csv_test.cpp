// CSV tables: parsing, error locations, length tables (formats.md section 3) and atomic,
// full-precision writing.

#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>
#include <random>
#include <string>

#include <unistd.h>
#include <catch2/catch.hpp>

#include "cdpm/core/error.hpp"
#include "cdpm/io/csv.hpp"
#include "test_support.hpp"

namespace {

namespace fs = std::filesystem;
using Catch::Matchers::Contains;

using cdpm::testing::TempDir;

}  // namespace

TEST_CASE("ParseCsv reads a header and rows and empty cells are missing samples", "[io]") {
  const cdpm::CsvTable t = cdpm::ParseCsv("t, x ,T1\r\n0,1.5,\r\n0.5, -2e-3 ,+4\r\n\r\n\n", "m.csv");
  CHECK(t.path == "m.csv");
  REQUIRE(t.columns == std::vector<std::string>{"t", "x", "T1"});
  REQUIRE(t.values.rows() == 2);
  REQUIRE(t.values.cols() == 3);
  CHECK(t.values(0, 1) == 1.5);
  CHECK(std::isnan(t.values(0, 2)));
  CHECK(t.values(1, 1) == -2e-3);
  CHECK(t.values(1, 2) == 4.0);
  CHECK(t.ColumnIndex("x") == 1);
  CHECK(t.ColumnIndex("T2") == -1);
  CHECK(cdpm::ParseCsv("a,b\n", "h.csv").values.rows() == 0);
}

TEST_CASE("ParseCsv errors name the file, the line and the column", "[io]") {
  SECTION("non-numeric cell") {
    REQUIRE_THROWS_WITH(
        cdpm::ParseCsv("t,L1\n0,1\n1,one\n", "a.csv"),
        Contains("a.csv:3: key 'L1': expected a finite number") && Contains("column 2, found 'one'"));
  }
  SECTION("non-finite cell") {
    REQUIRE_THROWS_WITH(cdpm::ParseCsv("t,L1\n0,nan\n", "a.csv"), Contains("a.csv:2: key 'L1'"));
    REQUIRE_THROWS_WITH(cdpm::ParseCsv("t,L1\n0,1e999\n", "a.csv"), Contains("a.csv:2: key 'L1'"));
  }
  SECTION("a number followed by junk") {
    REQUIRE_THROWS_WITH(cdpm::ParseCsv("t,L1\n0,1.0m\n", "a.csv"), Contains("a.csv:2: key 'L1'"));
  }
  SECTION("wrong cell count") {
    REQUIRE_THROWS_WITH(cdpm::ParseCsv("t,L1\n0,1\n1,2,3\n", "a.csv"),
                        Contains("a.csv:3: expected 2 cells as in the header (t,L1), found 3 cells"));
  }
  SECTION("empty header") {
    REQUIRE_THROWS_WITH(cdpm::ParseCsv("", "a.csv"), Contains("a.csv:1: expected a header row"));
    REQUIRE_THROWS_WITH(cdpm::ParseCsv("t,,L2\n", "a.csv"),
                        Contains("a.csv:1: key 'column 2': expected a column name"));
  }
  SECTION("duplicate column") {
    REQUIRE_THROWS_WITH(cdpm::ParseCsv("t,L1,L1\n", "a.csv"),
                        Contains("a.csv:1: key 'column 3'") && Contains("'L1', also column 2"));
  }
  SECTION("unreadable file") {
    REQUIRE_THROWS_WITH(cdpm::ReadCsv("/nonexistent/a.csv"), Contains("/nonexistent/a.csv"));
  }
}

TEST_CASE("ReadLengthTable reads t,L1..Ln", "[io]") {
  const TempDir dir("length_table");
  const std::string path = dir.Write("l.csv", "t,L1,L2\n0,26.4,20.1\n0.5,26.5,20.0\n1,26.6,19.9\n");
  const cdpm::LengthTable table = cdpm::ReadLengthTable(path, 2);
  CHECK(table.path == path);
  CHECK(table.t == Eigen::Vector3d(0.0, 0.5, 1.0));
  REQUIRE(table.L.rows() == 3);
  REQUIRE(table.L.cols() == 2);
  CHECK(table.L(2, 1) == 19.9);
}

TEST_CASE("ReadLengthTable rejects tables that break formats.md section 3", "[io]") {
  const TempDir dir("bad_length_table");
  auto require_error = [&](const std::string& text, const std::string& message) {
    const std::string path = dir.Write("l.csv", text);
    REQUIRE_THROWS_WITH(cdpm::ReadLengthTable(path, 2), Contains(path + message));
  };
  require_error("t,L1\n0,1\n1,1\n", ":1: expected the header t,L1,L2");
  require_error("t,L2,L1\n0,1,1\n1,1,1\n", ":1: expected the header t,L1,L2");
  require_error("t,L1,L2\n0,1,1\n", ":1: expected at least 2 rows");
  require_error("t,L1,L2\n0,1,1\n1,1,\n", ":3: key 'L2': expected a value");
  require_error("t,L1,L2\n0,1,1\n1,0,1\n", ":3: key 'L1': expected a positive length");
  require_error("t,L1,L2\n0,1,1\n1,1,1\n1,1,1\n", ":4: key 't': expected strictly increasing");
  require_error("t,L1,L2\n0,1,1\n-1,1,1\n", ":3: key 't'");
}

TEST_CASE("WriteCsvAtomically writes full precision and leaves no temporary file", "[io]") {
  const TempDir dir("write_csv");
  const std::string path = (dir.path / "out.csv").string();
  std::mt19937_64 rng(42);
  std::uniform_real_distribution<double> uniform(-1.0, 1.0);
  Eigen::MatrixXd values(50, 3);
  for (Eigen::Index r = 0; r < values.rows(); ++r) {
    values(r, 0) = 0.01 * static_cast<double>(r);
    values(r, 1) = uniform(rng) * std::pow(10.0, static_cast<double>(r % 40) - 20.0);
    values(r, 2) = 1.0 / 3.0 + static_cast<double>(r);
  }
  values(3, 2) = std::numeric_limits<double>::quiet_NaN();  // missing sample -> empty cell
  values(4, 1) = 1e-300;
  values(5, 1) = -0.0;
  cdpm::WriteCsvAtomically(path, {"t", "x", "T1"}, values);
  CHECK_FALSE(fs::exists(path + ".tmp"));

  const cdpm::CsvTable back = cdpm::ReadCsv(path);
  CHECK(back.columns == std::vector<std::string>{"t", "x", "T1"});
  REQUIRE(back.values.rows() == values.rows());
  CHECK(std::isnan(back.values(3, 2)));
  for (Eigen::Index r = 0; r < values.rows(); ++r) {
    for (Eigen::Index c = 0; c < values.cols(); ++c) {
      if (std::isnan(values(r, c))) continue;
      CHECK(back.values(r, c) == values(r, c));  // bit-exact round trip with %.17g
    }
  }

  // Overwriting an existing file replaces it whole.
  cdpm::WriteCsvAtomically(path, {"t"}, Eigen::MatrixXd::Constant(1, 1, 2.5));
  CHECK(cdpm::ReadCsv(path).values(0, 0) == 2.5);
}

TEST_CASE("WriteCsvAtomically reports an unwritable path and writes nothing", "[io]") {
  const TempDir dir("write_csv_fail");
  const std::string path = (dir.path / "missing_dir" / "out.csv").string();
  REQUIRE_THROWS_WITH(cdpm::WriteCsvAtomically(path, {"t"}, Eigen::MatrixXd::Zero(2, 1)),
                      Contains("out.csv.tmp"));
  CHECK_FALSE(fs::exists(path));
}
