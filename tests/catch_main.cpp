// The Catch2 main of every test program, with visible skips: a test that cannot run here
// (CDPM_SKIP, test_support.hpp) makes an otherwise passing run exit with kSkipReturnCode, which
// ctest reports as "Skipped" (SKIP_RETURN_CODE in tests/CMakeLists.txt) instead of "Passed".
#define CATCH_CONFIG_RUNNER
#include <catch2/catch.hpp>

#include "test_support.hpp"

namespace cdpm::testing {
int& SkippedTests() {
  static int n = 0;
  return n;
}
}  // namespace cdpm::testing

int main(int argc, char** argv) {
  const int result = Catch::Session().run(argc, argv);
  if (result == 0 && cdpm::testing::SkippedTests() > 0) return cdpm::testing::kSkipReturnCode;
  return result;
}
