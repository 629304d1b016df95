#include "cdpm/core/error.hpp"

#include <cstdio>
#include <cstdlib>

namespace cdpm {
namespace {
std::string Compose(const std::string& file, int line, const std::string& key,
                    const std::string& expected, const std::string& found) {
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

Error::Error(std::string file, int line, std::string key, std::string expected, std::string found)
    : std::runtime_error(Compose(file, line, key, expected, found)),
      file_(std::move(file)),
      line_(line),
      key_(std::move(key)) {}

namespace internal {
void DemandFailed(const char* condition, const char* file, int line, const std::string& message) {
  std::fprintf(stderr, "cdpm internal error at %s:%d: %s (%s)\n", file, line, message.c_str(),
               condition);
  std::abort();
}
}  // namespace internal
}  // namespace cdpm
