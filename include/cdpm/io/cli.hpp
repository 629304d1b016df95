#pragma once
/// @file
/// Command-line values for the apps: whole-string numbers and comma lists. The Parse* functions
/// only say whether the text is a value at all, strictly: no trailing characters, no empty item,
/// nothing non-finite. IntegerOption and NumberOption also check the range and throw the
/// cdpm::Error the apps report (exit 2): the option, what was expected, what was found.

#include <cmath>
#include <cstddef>
#include <cstdio>
#include <optional>
#include <sstream>
#include <string>
#include <vector>

#include "cdpm/core/error.hpp"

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

/// "[lo, hi]" with both numbers as %g writes them ("[1e-14, 0.01]").
inline std::string RangeText(double lo, double hi) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "[%g, %g]", lo, hi);
  return buf;
}

/// The whole of `text` as an integer in [lo, hi], for `option`; anything else (not an integer,
/// "1e10", a value beyond long long, outside the range) throws
/// cdpm::Error(option, "an integer in [lo, hi]" + what, "'text'"). `what` says what it counts,
/// e.g. " (nodes per cable)".
inline long long IntegerOption(const std::string& option, const std::string& text, long long lo, long long hi,
                               const std::string& what = "") {
  const std::optional<long long> v = ParseWholeInteger(text);
  if (!v || *v < lo || *v > hi) {
    throw Error("", 0, option,
                "an integer in [" + std::to_string(lo) + ", " + std::to_string(hi) + "]" + what,
                "'" + text + "'");
  }
  return *v;
}

/// The whole of `text` as a finite number x with ok(x), for `option`; else throws
/// cdpm::Error(option, expected, "'text'"), e.g. NumberOption("--t-end", v, "a time > 0 (s)",
/// [](double t) { return t > 0.0; }).
template <class Predicate>
double NumberOption(const std::string& option, const std::string& text, const std::string& expected,
                    Predicate ok) {
  const std::optional<double> x = ParseFiniteNumber(text);
  if (!x || !ok(*x)) throw Error("", 0, option, expected, "'" + text + "'");
  return *x;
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
