#pragma once
/// @file
/// Private to the library (not installed): the checks behind cdpm::Validate, with a hook
/// that lets the case reader put the line of the offending key into the error.

#include <functional>
#include <string>

#include "cdpm/model/case.hpp"

namespace cdpm::internal {

/// 1-based line of a key path such as "cables[2].attachment" in the case file, 0 when unknown.
using LineOfKey = std::function<int(const std::string& key_path)>;

/// Validate(c), except that the line of the offending key comes from `line_of_key`.
/// @throws cdpm::Error(c.path, line_of_key(key), key, expected, found) at the first problem.
void ValidateCase(const Case& c, const LineOfKey& line_of_key);

}  // namespace cdpm::internal
