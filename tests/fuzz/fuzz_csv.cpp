// libFuzzer target: the CSV reader (ParseCsv) and the length-table reader (formats.md section 3)
// over an in-memory buffer. The first byte picks the number of cables (1..8) of the length
// table; the rest is the CSV text. Bad input must come back as cdpm::Error.
#include <cstddef>
#include <cstdint>
#include <string>

#include "cdpm/core/error.hpp"
#include "cdpm/io/csv.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size == 0) return 0;
  const int cables = 1 + data[0] % 8;
  const std::string text(reinterpret_cast<const char*>(data) + 1, size - 1);
  try {
    const cdpm::CsvTable csv = cdpm::ParseCsv(text, "fuzz.csv");
    for (const std::string& name : csv.columns) (void)csv.ColumnIndex(name);
    const cdpm::LengthTable t = cdpm::LengthTableFromCsv(csv, cables);
    (void)t;
  } catch (const cdpm::Error&) {
  }
  return 0;
}
