#include "cdpm/io/json.hpp"

#include <cmath>
#include <cstdio>

namespace cdpm {

std::string JsonQuote(const std::string& s) {
  std::string o = "\"";
  for (char ch : s) {
    switch (ch) {
      case '"':
        o += "\\\"";
        break;
      case '\\':
        o += "\\\\";
        break;
      case '\n':
        o += "\\n";
        break;
      case '\t':
        o += "\\t";
        break;
      default:
        if (static_cast<unsigned char>(ch) < 0x20) {
          char buf[8];
          std::snprintf(buf, sizeof buf, "\\u%04x", ch);
          o += buf;
        } else {
          o += ch;
        }
    }
  }
  return o + "\"";
}

void JsonWriter::Separator() {
  if (after_key_) {
    after_key_ = false;
    return;
  }
  if (!first_.empty()) {
    if (!first_.back()) out_ << ",";
    first_.back() = false;
  }
}

JsonWriter& JsonWriter::BeginObject() {
  Separator();
  out_ << "{";
  first_.push_back(true);
  return *this;
}
JsonWriter& JsonWriter::EndObject() {
  first_.pop_back();
  out_ << "}";
  return *this;
}
JsonWriter& JsonWriter::BeginArray() {
  Separator();
  out_ << "[";
  first_.push_back(true);
  return *this;
}
JsonWriter& JsonWriter::EndArray() {
  first_.pop_back();
  out_ << "]";
  return *this;
}
JsonWriter& JsonWriter::Key(const std::string& k) {
  Separator();
  out_ << JsonQuote(k) << ":";
  after_key_ = true;
  return *this;
}
JsonWriter& JsonWriter::Value(double v) {
  Separator();
  if (!std::isfinite(v)) {
    out_ << "null";
  } else {
    char buf[32];
    std::snprintf(buf, sizeof buf, "%.17g", v);
    out_ << buf;
  }
  return *this;
}
JsonWriter& JsonWriter::Value(int v) {
  Separator();
  out_ << v;
  return *this;
}
JsonWriter& JsonWriter::Value(bool v) {
  Separator();
  out_ << (v ? "true" : "false");
  return *this;
}
JsonWriter& JsonWriter::Value(const std::string& v) {
  Separator();
  out_ << JsonQuote(v);
  return *this;
}
JsonWriter& JsonWriter::Value(const Eigen::VectorXd& v) {
  BeginArray();
  for (Eigen::Index i = 0; i < v.size(); ++i) Value(v(i));
  return EndArray();
}
JsonWriter& JsonWriter::Value(const Eigen::MatrixXd& m) {
  BeginArray();
  for (Eigen::Index i = 0; i < m.rows(); ++i) Value(Eigen::VectorXd(m.row(i).transpose()));
  return EndArray();
}

}  // namespace cdpm
