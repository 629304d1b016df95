#include "cdpm/core/error.hpp"

#include <cstdio>
#include <cstdlib>

namespace cdpm {
namespace {
std::string Compose(const std::string& file, int line, const std::string& key, const std::string& expected,
                    const std::string& found) {
  // Built with append(): GCC 12 warns (-Wrestrict, a known false positive) on the operator+ chain.
  std::string msg;
  if (!file.empty()) {
    msg.append(file);
    if (line > 0) msg.append(":").append(std::to_string(line));
    msg.append(": ");
  }
  if (!key.empty()) msg.append("key '").append(key).append("': ");
  if (!expected.empty()) msg.append("expected ").append(expected);
  if (!found.empty()) msg.append(expected.empty() ? "found " : ", found ").append(found);
  return msg;
}
}  // namespace

Error::Error(std::string file, int line, std::string key, std::string expected, std::string found,
             ErrorCategory category)
    : std::runtime_error(Compose(file, line, key, expected, found)),
      file_(std::move(file)),
      line_(line),
      key_(std::move(key)),
      category_(category) {}

int ExitCode(ErrorCategory category) {
  switch (category) {
    case ErrorCategory::kBadInput:
      return 2;
    case ErrorCategory::kSolverFailure:
      return 1;
    case ErrorCategory::kIo:
      return 3;
  }
  return 2;
}

const char* ToString(ErrorCategory category) {
  switch (category) {
    case ErrorCategory::kBadInput:
      return "bad_input";
    case ErrorCategory::kSolverFailure:
      return "solver_failure";
    case ErrorCategory::kIo:
      return "io";
  }
  return "bad_input";
}

namespace internal {
void DemandFailed(const char* condition, const char* file, int line, const std::string& message) {
  std::fprintf(stderr, "cdpm internal error at %s:%d: %s (%s)\n", file, line, message.c_str(), condition);
  std::abort();
}
}  // namespace internal
}  // namespace cdpm
