#pragma once
/// @file
/// Comma-separated tables: cable length tables (formats.md section 3), measurement tables
/// (section 4) and the simulator's own outputs. One header row of column names, then one row
/// of numbers per sample; an empty cell is a missing sample. No quoting, no comments.

#include <string>
#include <vector>

#include <Eigen/Core>

#include "cdpm/model/case.hpp"

namespace cdpm {

/// A numeric table as read from a CSV file.
struct CsvTable {
  std::string path;                  ///< file it was read from (as given)
  std::vector<std::string> columns;  ///< header names, unique, in file order
  /// rows = samples, cols = columns; NaN = empty cell (missing sample).
  /// Row k was on line k + 2 of the file (line 1 is the header).
  Eigen::MatrixXd values;

  /// Index of the column with this name, or -1.
  int ColumnIndex(const std::string& name) const;
};

/// Parse CSV text. Cells are trimmed of blanks; lines may end in CRLF; blank lines after the
/// last row are ignored (a blank line inside the table is a row of empty cells).
/// @throws cdpm::Error naming path_for_messages, the 1-based line and the column for an empty
///   file, an empty or duplicate column name, a row with the wrong number of cells, a cell
///   that is not a finite number, a NUL byte, or a table beyond the limits of
///   cdpm/core/limits.hpp (text, rows, columns, cells: checked before the table is allocated).
CsvTable ParseCsv(const std::string& text, const std::string& path_for_messages);

/// Read a CSV file (see ParseCsv). @throws cdpm::Error also when the file cannot be read, is not
/// a regular file or a pipe, or is larger than limits::kMaxCsvFileBytes.
CsvTable ReadCsv(const std::string& path);

/// Read a cable length table (formats.md section 3): header exactly `t,L1,...,Ln` with
/// n = num_cables, at least 2 rows, t (s) strictly increasing, every length (m) present,
/// finite and positive. Lj is the unstretched free length of cable j in case-file order.
/// @throws cdpm::Error naming the file, the line and the column of the first problem.
LengthTable ReadLengthTable(const std::string& path, int num_cables);

/// The length table in `csv` (ReadLengthTable without the file: the checks and messages are the
/// same, naming csv.path).
LengthTable LengthTableFromCsv(const CsvTable& csv, int num_cables);

/// Write a table with full double precision (%.17g; NaN as an empty cell) so that ReadCsv
/// gives back the same numbers (infinities are written as inf, which ReadCsv rejects). The file appears
/// complete or not at all (cdpm/io/atomic_file.hpp: path + ".tmp", fsync, rename). columns.size() must equal
/// values.cols() and no column name may contain a comma or a line break (programming errors: abort).
/// @throws cdpm::Error (category kIo) when the file cannot be written completely.
void WriteCsvAtomically(const std::string& path, const std::vector<std::string>& columns,
                        const Eigen::MatrixXd& values);

}  // namespace cdpm
