#pragma once
/// @file
/// Private to the library: reading an input file whole, with a size cap, for the case and CSV
/// readers (docs/limits.md).

#include <cstddef>
#include <string>

namespace cdpm::internal {

/// The bytes of the file at `path`. A regular file or a pipe (`<(...)`, /dev/stdin); anything
/// else (a directory, a device such as /dev/zero, a socket) is an error, and so is a file of more
/// than `max_bytes`, which is found out before it is read (regular files) or after reading
/// max_bytes + 1 bytes (pipes). `what` says what the file should be ("a case file").
/// @throws cdpm::Error(path, 0, "", what + ..., what was found).
std::string ReadTextFile(const std::string& path, std::size_t max_bytes, const std::string& what);

/// Throws cdpm::Error(path, line, "", "text without NUL bytes ...", "a NUL byte at column C") for
/// the first NUL byte of `text`: a binary file given by mistake, and YAML parsers word it badly.
void RejectNulBytes(const std::string& text, const std::string& path, const std::string& what);

/// "4 MiB", "256 MiB", "1.5 kiB": for the messages.
std::string FormatBytes(std::size_t bytes);

}  // namespace cdpm::internal
