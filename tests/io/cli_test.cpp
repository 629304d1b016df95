// Command-line values (cdpm/io/cli.hpp), shared by the four apps: strict whole-string parsing.
#include <catch2/catch.hpp>

#include "cdpm/io/cli.hpp"

using namespace cdpm;

TEST_CASE("command-line numbers are parsed whole or not at all", "[io]") {
  CHECK(ParseFiniteNumber("1.5").value() == 1.5);
  CHECK(ParseFiniteNumber("-2e-3").value() == -2e-3);
  for (const char* bad : {"", "1.5x", "1,5", " ", "x", "inf", "nan", "1e999"}) {
    INFO("'" << bad << "'");
    CHECK_FALSE(ParseFiniteNumber(bad).has_value());
  }
  CHECK(ParseWholeInteger("42").value() == 42);
  for (const char* bad : {"", "4.2", "42k", "99999999999999999999"}) {
    INFO("'" << bad << "'");
    CHECK_FALSE(ParseWholeInteger(bad).has_value());
  }
}

TEST_CASE("command-line lists keep a trailing empty item so that callers reject it", "[io]") {
  CHECK(SplitList("a,b", ',') == std::vector<std::string>{"a", "b"});
  CHECK(SplitList("a,b,", ',') == std::vector<std::string>{"a", "b", ""});
  CHECK(SplitList("a,,b", ',') == std::vector<std::string>{"a", "", "b"});
  CHECK(SplitList("", ',').empty());
  CHECK(SplitList("1:2:3", ':').size() == 3);
}
