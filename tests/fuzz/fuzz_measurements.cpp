// libFuzzer target: the measurement-table readers of cdpm_compare (formats.md section 4) over an
// in-memory buffer: a static table (one row per pose) and a time series, with their noise
// estimates and outlier screen, against a point-mass case and a rigid-body case from data/. The first byte
// picks the case and the kind of table; the rest is the CSV text. Bad input must come back as cdpm::Error.
#include <cstddef>
#include <cstdint>
#include <string>

#include "cdpm/compare/dynamic_compare.hpp"
#include "cdpm/compare/static_compare.hpp"
#include "cdpm/core/error.hpp"
#include "cdpm/io/case_reader.hpp"
#include "cdpm/io/csv.hpp"

namespace {
const cdpm::Case& PointCase() {
  static const cdpm::Case c = cdpm::LoadCase(std::string(CDPM_FUZZ_DATA_DIR) + "/compare/point4.yaml");
  return c;
}
const cdpm::Case& RigidCase() {
  static const cdpm::Case c = cdpm::LoadCase(std::string(CDPM_FUZZ_DATA_DIR) + "/fast50m.yaml");
  return c;
}
}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size == 0) return 0;
  const cdpm::Case& c = (data[0] & 1) ? RigidCase() : PointCase();
  const bool dynamic = (data[0] & 2) != 0;
  const std::string text(reinterpret_cast<const char*>(data) + 1, size - 1);
  try {
    const cdpm::CsvTable csv = cdpm::ParseCsv(text, "fuzz.csv");
    if (dynamic) {
      cdpm::DynamicTable t = cdpm::DynamicTableFromCsv(csv, c);
      const Eigen::VectorXd sigma = cdpm::DynamicNoise(t, {});
      (void)cdpm::ExcludeOutliers(t, sigma);
    } else {
      const cdpm::StaticTable t = cdpm::StaticTableFromCsv(csv, c);
      (void)cdpm::ChannelNoise(t, {});
    }
  } catch (const cdpm::Error&) {
  }
  return 0;
}
