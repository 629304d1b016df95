#pragma once
/// @file
/// A minimal streaming JSON writer for reports (no dependency): objects, arrays, numbers
/// (17 significant digits; non-finite numbers are written as null), strings, booleans.

#include <sstream>
#include <string>
#include <vector>

#include <Eigen/Core>

namespace cdpm {

class JsonWriter {
 public:
  JsonWriter& BeginObject();
  JsonWriter& EndObject();
  JsonWriter& BeginArray();
  JsonWriter& EndArray();
  /// Key of the next value (inside an object).
  JsonWriter& Key(const std::string& k);
  JsonWriter& Value(double v);
  JsonWriter& Value(int v);
  JsonWriter& Value(bool v);
  JsonWriter& Value(const std::string& v);
  JsonWriter& Value(const char* v) { return Value(std::string(v)); }
  /// A vector as an array, a matrix as an array of rows.
  JsonWriter& Value(const Eigen::VectorXd& v);
  JsonWriter& Value(const Eigen::MatrixXd& m);
  std::string str() const { return out_.str(); }

 private:
  void Separator();
  std::ostringstream out_;
  std::vector<bool> first_;  // per open container: no element written yet
  bool after_key_ = false;
};

/// JSON string literal with escapes.
std::string JsonQuote(const std::string& s);

}  // namespace cdpm
