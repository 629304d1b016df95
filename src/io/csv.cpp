#include "cdpm/io/csv.hpp"

#include <algorithm>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <optional>
#include <sstream>
#include <string_view>

#include "cdpm/core/error.hpp"
#include "cdpm/core/limits.hpp"
#include "cdpm/io/atomic_file.hpp"
#include "text_file.hpp"

namespace cdpm {
namespace {

std::string_view Trim(std::string_view s) {
  const auto first = s.find_first_not_of(" \t");
  if (first == std::string_view::npos) return {};
  const auto last = s.find_last_not_of(" \t");
  return s.substr(first, last - first + 1);
}

std::vector<std::string_view> SplitLines(std::string_view text) {
  std::vector<std::string_view> lines;
  std::size_t start = 0;
  while (start <= text.size()) {
    const std::size_t end = text.find('\n', start);
    std::string_view line =
        text.substr(start, end == std::string_view::npos ? std::string_view::npos : end - start);
    if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
    lines.push_back(line);
    if (end == std::string_view::npos) break;
    start = end + 1;
  }
  // Trailing blank lines (including the empty "line" after a final newline) are not rows.
  while (!lines.empty() && Trim(lines.back()).empty()) lines.pop_back();
  return lines;
}

std::vector<std::string_view> SplitCells(std::string_view line) {
  std::vector<std::string_view> cells;
  std::size_t start = 0;
  while (true) {
    const std::size_t comma = line.find(',', start);
    if (comma == std::string_view::npos) {
      cells.push_back(Trim(line.substr(start)));
      return cells;
    }
    cells.push_back(Trim(line.substr(start, comma - start)));
    start = comma + 1;
  }
}

/// The whole cell as a number, or nullopt. Non-finite spellings (inf, nan) parse and are
/// rejected by the caller with a clearer message.
std::optional<double> ParseNumber(std::string_view cell) {
  if (!cell.empty() && cell.front() == '+') cell.remove_prefix(1);
  double value = 0.0;
  const auto [end, ec] = std::from_chars(cell.data(), cell.data() + cell.size(), value);
  if (ec != std::errc() || end != cell.data() + cell.size()) return std::nullopt;
  return value;
}

std::string FormatNumber(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.10g", v);
  return buf;
}

std::string Quoted(std::string_view s) { return "'" + std::string(s) + "'"; }

std::string JoinColumns(const std::vector<std::string>& columns) {
  std::string s;
  for (std::size_t k = 0; k < columns.size(); ++k) s += (k > 0 ? "," : "") + columns[k];
  return s;
}

/// Line of the file where row k of the table was (the header is line 1).
int LineOfRow(Eigen::Index k) { return static_cast<int>(k) + 2; }

std::string ColumnLabel(const CsvTable& table, Eigen::Index col) {
  return table.columns[static_cast<std::size_t>(col)];
}

}  // namespace

int CsvTable::ColumnIndex(const std::string& name) const {
  for (std::size_t k = 0; k < columns.size(); ++k) {
    if (columns[k] == name) return static_cast<int>(k);
  }
  return -1;
}

CsvTable ParseCsv(const std::string& text, const std::string& path_for_messages) {
  const std::string& path = path_for_messages;
  if (text.size() > limits::kMaxCsvFileBytes) {
    throw Error(path, 0, "", "a CSV file of at most " + internal::FormatBytes(limits::kMaxCsvFileBytes),
                internal::FormatBytes(text.size()));
  }
  internal::RejectNulBytes(text, path, "a CSV table");
  std::string_view body = text;
  if (body.substr(0, 3) == "\xEF\xBB\xBF") body.remove_prefix(3);  // UTF-8 byte-order mark
  // The size of the table, checked before anything of that size is allocated.
  const auto newlines = static_cast<long>(std::count(body.begin(), body.end(), '\n'));
  if (newlines > limits::kMaxCsvRows + 1) {
    throw Error(path, 0, "", "a table of at most " + std::to_string(limits::kMaxCsvRows) + " rows",
                std::to_string(newlines) + " lines");
  }
  const std::string_view first_line = body.substr(0, body.find('\n'));
  const auto header_cells = 1 + static_cast<long>(std::count(first_line.begin(), first_line.end(), ','));
  if (header_cells > limits::kMaxCsvColumns) {
    throw Error(path, 1, "", "a table of at most " + std::to_string(limits::kMaxCsvColumns) + " columns",
                std::to_string(header_cells) + " columns");
  }
  if (static_cast<double>(header_cells) * static_cast<double>(newlines) >
      static_cast<double>(limits::kMaxCsvCells)) {
    throw Error(path, 0, "", "a table of at most " + std::to_string(limits::kMaxCsvCells) + " cells",
                std::to_string(header_cells) + " columns x " + std::to_string(newlines) + " rows");
  }
  const std::vector<std::string_view> lines = SplitLines(body);
  if (lines.empty()) throw Error(path, 1, "", "a header row of column names", "an empty file");

  CsvTable table;
  table.path = path;
  const std::vector<std::string_view> header = SplitCells(lines[0]);
  for (std::size_t k = 0; k < header.size(); ++k) {
    const std::string label = "column " + std::to_string(k + 1);
    if (header[k].empty()) throw Error(path, 1, label, "a column name", "an empty cell");
    const std::string name(header[k]);
    const int previous = table.ColumnIndex(name);
    if (previous >= 0) {
      throw Error(path, 1, label, "a column name not used before",
                  Quoted(name) + ", also column " + std::to_string(previous + 1));
    }
    table.columns.push_back(name);
  }

  const auto num_cols = static_cast<Eigen::Index>(table.columns.size());
  const auto num_rows = static_cast<Eigen::Index>(lines.size() - 1);
  table.values.resize(num_rows, num_cols);
  for (Eigen::Index r = 0; r < num_rows; ++r) {
    const int line = LineOfRow(r);
    const std::vector<std::string_view> cells = SplitCells(lines[static_cast<std::size_t>(r) + 1]);
    if (static_cast<Eigen::Index>(cells.size()) != num_cols) {
      throw Error(path, line, "",
                  std::to_string(num_cols) + " cells as in the header (" + JoinColumns(table.columns) + ")",
                  std::to_string(cells.size()) + " cells");
    }
    for (Eigen::Index col = 0; col < num_cols; ++col) {
      const std::string_view cell = cells[static_cast<std::size_t>(col)];
      if (cell.empty()) {
        table.values(r, col) = std::numeric_limits<double>::quiet_NaN();
        continue;
      }
      const std::optional<double> value = ParseNumber(cell);
      if (!value || !std::isfinite(*value)) {
        throw Error(path, line, ColumnLabel(table, col),
                    "a finite number or an empty cell in column " + std::to_string(col + 1), Quoted(cell));
      }
      table.values(r, col) = *value;
    }
  }
  return table;
}

CsvTable ReadCsv(const std::string& path) {
  return ParseCsv(internal::ReadTextFile(path, limits::kMaxCsvFileBytes, "CSV file"), path);
}

LengthTable ReadLengthTable(const std::string& path, int num_cables) {
  return LengthTableFromCsv(ReadCsv(path), num_cables);
}

LengthTable LengthTableFromCsv(const CsvTable& csv, int num_cables) {
  CDPM_DEMAND(num_cables > 0, "a length table needs at least one cable");
  const std::string& path = csv.path;

  std::vector<std::string> expected = {"t"};
  for (int j = 1; j <= num_cables; ++j) expected.push_back("L" + std::to_string(j));
  if (csv.columns != expected) {
    throw Error(path, 1, "", "the header " + JoinColumns(expected) + " (one length per cable)",
                JoinColumns(csv.columns));
  }
  if (csv.values.rows() < 2) {
    throw Error(path, 1, "", "at least 2 rows of samples after the header",
                std::to_string(csv.values.rows()) + (csv.values.rows() == 1 ? " row" : " rows"));
  }
  for (Eigen::Index r = 0; r < csv.values.rows(); ++r) {
    for (Eigen::Index col = 0; col < csv.values.cols(); ++col) {
      const double v = csv.values(r, col);
      if (std::isnan(v)) {
        throw Error(path, LineOfRow(r), ColumnLabel(csv, col),
                    "a value (a length table has no missing samples)", "an empty cell");
      }
      if (col > 0 && !(v > 0.0)) {
        throw Error(path, LineOfRow(r), ColumnLabel(csv, col), "a positive length (m)", FormatNumber(v));
      }
    }
    if (r > 0 && !(csv.values(r, 0) > csv.values(r - 1, 0))) {
      throw Error(
          path, LineOfRow(r), "t", "strictly increasing times (s)",
          "t = " + FormatNumber(csv.values(r, 0)) + " after t = " + FormatNumber(csv.values(r - 1, 0)));
    }
  }

  LengthTable table;
  table.path = path;
  table.t = csv.values.col(0);
  table.L = csv.values.rightCols(num_cables);
  return table;
}

void WriteCsvAtomically(const std::string& path, const std::vector<std::string>& columns,
                        const Eigen::MatrixXd& values) {
  CDPM_DEMAND(static_cast<Eigen::Index>(columns.size()) == values.cols(),
              "one column name per column of values");
  for (const std::string& name : columns) {
    CDPM_DEMAND(!name.empty() && name.find_first_of(",\r\n") == std::string::npos,
                "a CSV column name must be non-empty, without commas or line breaks");
  }

  AtomicFileWriter file(path);
  std::string line = JoinColumns(columns) + "\n";
  file.Write(line);
  char cell[40];
  for (Eigen::Index r = 0; r < values.rows(); ++r) {
    line.clear();
    for (Eigen::Index col = 0; col < values.cols(); ++col) {
      if (col > 0) line += ',';
      const double v = values(r, col);
      if (!std::isnan(v)) {
        std::snprintf(cell, sizeof cell, "%.17g", v);
        line += cell;
      }
    }
    line += '\n';
    file.Write(line);
  }
  file.Commit();
}

}  // namespace cdpm
