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

/// What kind of failure an Error reports; the tools map it to their exit status with ExitCode
/// (docs/guarantees.md), never by reading the message.
enum class ErrorCategory {
  kBadInput,       ///< the user's input (case, table, option, output path) is wrong: exit 2
  kSolverFailure,  ///< the input is well formed but the model cannot be solved/run on it: exit 1
  kIo,             ///< an output could not be written completely (full disk, I/O error): exit 3
};

/// The exit status the tools use for a category: kBadInput 2, kSolverFailure 1, kIo 3.
int ExitCode(ErrorCategory category);
const char* ToString(ErrorCategory category);

/// Error raised for bad user input (case files, CSV tables, command-line values), and, with
/// another category, for solver failures and output errors that end a tool's run.
/// what() is one human-readable line; the parts are kept for programmatic use.
class Error : public std::runtime_error {
 public:
  explicit Error(const std::string& message, ErrorCategory category = ErrorCategory::kBadInput)
      : std::runtime_error(message), category_(category) {}

  /// "FILE:LINE: key 'KEY': expected EXPECTED, found FOUND". Any part may be empty
  /// (line <= 0 means unknown) and is then left out of the message.
  Error(std::string file, int line, std::string key, std::string expected, std::string found,
        ErrorCategory category = ErrorCategory::kBadInput);

  const std::string& file() const { return file_; }
  int line() const { return line_; }
  const std::string& key() const { return key_; }
  ErrorCategory category() const { return category_; }
  /// ExitCode(category()).
  int exit_code() const { return ExitCode(category_); }

 private:
  std::string file_;
  int line_ = 0;
  std::string key_;
  ErrorCategory category_ = ErrorCategory::kBadInput;
};

namespace internal {
[[noreturn]] void DemandFailed(const char* condition, const char* file, int line, const std::string& message);
}  // namespace internal

}  // namespace cdpm

/// Internal invariant: aborts with a message in every build type. Not for user input.
#define CDPM_DEMAND(condition, message)                                          \
  do {                                                                           \
    if (!(condition)) {                                                          \
      ::cdpm::internal::DemandFailed(#condition, __FILE__, __LINE__, (message)); \
    }                                                                            \
  } while (false)
