#pragma once
/// @file
/// Error handling: the three tiers of the house style.
///  - bad user input throws cdpm::Error, whose message names the file, line, key, what was
///    expected and what was found;
///  - internal invariants abort through CDPM_DEMAND (active in every build type);
///  - debug-only checks use assert().

#include <stdexcept>
#include <string>

namespace cdpm {

/// Error raised for bad user input (case files, CSV tables, command-line values).
/// what() is one human-readable line; the parts are kept for programmatic use.
class Error : public std::runtime_error {
 public:
  explicit Error(const std::string& message) : std::runtime_error(message) {}

  /// "FILE:LINE: key 'KEY': expected EXPECTED, found FOUND". Any part may be empty
  /// (line <= 0 means unknown) and is then left out of the message.
  Error(std::string file, int line, std::string key, std::string expected, std::string found);

  const std::string& file() const { return file_; }
  int line() const { return line_; }
  const std::string& key() const { return key_; }

 private:
  std::string file_;
  int line_ = 0;
  std::string key_;
};

namespace internal {
[[noreturn]] void DemandFailed(const char* condition, const char* file, int line,
                               const std::string& message);
}  // namespace internal

}  // namespace cdpm

/// Internal invariant: aborts with a message in every build type. Not for user input.
#define CDPM_DEMAND(condition, message)                                         \
  do {                                                                          \
    if (!(condition)) {                                                         \
      ::cdpm::internal::DemandFailed(#condition, __FILE__, __LINE__, (message)); \
    }                                                                           \
  } while (false)
