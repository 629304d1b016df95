#pragma once
/// @file
/// Command-line values for the apps: whole-string numbers and comma lists. The apps word their
/// own errors (a cdpm::Error naming the option and what it expects); these only say whether the
/// text is a value at all, strictly: no trailing characters, no empty item, nothing non-finite.

#include <cmath>
#include <cstddef>
#include <optional>
#include <sstream>
#include <string>
#include <vector>

namespace cdpm {

/// The whole of `text` as a finite number (std::stod syntax); nullopt when it is empty, has
/// characters left over ("1.5x", "1,5") or is not finite ("inf", "nan", "1e999").
inline std::optional<double> ParseFiniteNumber(const std::string& text) {
  std::size_t used = 0;
  double x = 0.0;
  try {
    x = std::stod(text, &used);
  } catch (...) {
    return std::nullopt;
  }
  if (used != text.size() || !std::isfinite(x)) return std::nullopt;
  return x;
}

/// The whole of `text` as an integer (std::stoll syntax); nullopt as for ParseFiniteNumber.
inline std::optional<long long> ParseWholeInteger(const std::string& text) {
  std::size_t used = 0;
  long long v = 0;
  try {
    v = std::stoll(text, &used);
  } catch (...) {
    return std::nullopt;
  }
  if (used != text.size()) return std::nullopt;
  return v;
}

/// `s` split at `sep`. A trailing separator gives a trailing empty item ("a,b," -> a, b, ""),
/// so that a caller which rejects empty items rejects it too; "" gives no items.
inline std::vector<std::string> SplitList(const std::string& s, char sep) {
  std::vector<std::string> parts;
  std::stringstream ss(s);
  std::string item;
  while (std::getline(ss, item, sep)) parts.push_back(item);
  if (!s.empty() && s.back() == sep) parts.emplace_back();
  return parts;
}

}  // namespace cdpm
