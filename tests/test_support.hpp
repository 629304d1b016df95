#pragma once
// Helpers shared by the test programs (not part of the library).
#include <filesystem>
#include <fstream>
#include <string>

#include <unistd.h>

namespace cdpm::testing {

/// Exit status of a test program whose tests passed but one was skipped (ctest SKIP_RETURN_CODE).
inline constexpr int kSkipReturnCode = 77;
/// Number of skipped tests in this run (tests/catch_main.cpp).
int& SkippedTests();

/// Skips the current Catch2 test visibly: a warning with the reason, and the program exits with
/// kSkipReturnCode when everything else passed, so ctest lists the test as skipped.
#define CDPM_SKIP(reason)              \
  do {                                 \
    WARN("SKIPPED: " << reason);       \
    ++::cdpm::testing::SkippedTests(); \
    return;                            \
  } while (false)

/// A scratch directory, removed at the end of the test.
struct TempDir {
  std::filesystem::path path;
  explicit TempDir(const std::string& name)
      : path(std::filesystem::temp_directory_path() / ("cdpm_" + name + "_" + std::to_string(::getpid()))) {
    std::filesystem::remove_all(path);
    std::filesystem::create_directories(path);
  }
  ~TempDir() { std::filesystem::remove_all(path); }
  TempDir(const TempDir&) = delete;
  TempDir& operator=(const TempDir&) = delete;
  /// Writes `text` to `file` inside the directory (bytes as given); returns its path.
  std::string Write(const std::string& file, const std::string& text) const {
    std::ofstream(path / file, std::ios::binary) << text;
    return (path / file).string();
  }
};

}  // namespace cdpm::testing
