// libFuzzer target: the case reader (ParseCase, with Validate) over an in-memory buffer.
// Bad input must come back as cdpm::Error; anything else (another exception, a crash, a
// sanitizer report, a hang, an allocation beyond -malloc_limit_mb) is a finding.
#include <cstddef>
#include <cstdint>
#include <string>

#include "cdpm/core/error.hpp"
#include "cdpm/io/case_reader.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  try {
    // Relative drive.lengths paths resolve against data/, so the seeds' tables are found.
    const cdpm::Case c = cdpm::ParseCase(text, "fuzz.yaml", CDPM_FUZZ_DATA_DIR);
    (void)c;
  } catch (const cdpm::Error&) {
  }
  return 0;
}
