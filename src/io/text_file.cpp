#include "text_file.hpp"

#include <sys/stat.h>

#include <algorithm>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <memory>

#include "cdpm/core/error.hpp"

namespace cdpm::internal {

std::string FormatBytes(std::size_t bytes) {
  char buf[32];
  if (bytes >= (std::size_t{1} << 20)) {
    std::snprintf(buf, sizeof buf, "%.4g MiB", static_cast<double>(bytes) / (1 << 20));
  } else if (bytes >= 1024) {
    std::snprintf(buf, sizeof buf, "%.4g kiB", static_cast<double>(bytes) / 1024);
  } else {
    std::snprintf(buf, sizeof buf, "%zu bytes", bytes);
  }
  return buf;
}

namespace {

const char* KindOf(mode_t mode) {
  if (S_ISDIR(mode)) return "a directory";
  if (S_ISCHR(mode)) return "a character device";
  if (S_ISBLK(mode)) return "a block device";
  if (S_ISSOCK(mode)) return "a socket";
  return "not a regular file";
}

struct FileCloser {
  void operator()(std::FILE* f) const { std::fclose(f); }
};

}  // namespace

std::string ReadTextFile(const std::string& path, std::size_t max_bytes, const std::string& what) {
  struct stat st {};
  if (::stat(path.c_str(), &st) != 0) throw Error(path, 0, "", "a readable " + what, std::strerror(errno));
  if (!S_ISREG(st.st_mode) && !S_ISFIFO(st.st_mode)) {
    throw Error(path, 0, "", "a readable " + what + " (a regular file or a pipe)", KindOf(st.st_mode));
  }
  const std::string too_large = "a " + what + " of at most " + FormatBytes(max_bytes);
  if (S_ISREG(st.st_mode) && static_cast<std::size_t>(st.st_size) > max_bytes) {
    throw Error(path, 0, "", too_large, FormatBytes(static_cast<std::size_t>(st.st_size)));
  }
  const std::unique_ptr<std::FILE, FileCloser> file(std::fopen(path.c_str(), "rb"));
  if (!file) throw Error(path, 0, "", "a readable " + what, std::strerror(errno));
  std::string text;
  char buf[65536];
  while (true) {
    const std::size_t got = std::fread(buf, 1, sizeof buf, file.get());
    if (got > 0) {
      if (text.size() + got > max_bytes) throw Error(path, 0, "", too_large, "more than that");
      text.append(buf, got);
    }
    if (got < sizeof buf) break;
  }
  if (std::ferror(file.get())) throw Error(path, 0, "", "a readable " + what, "a read error");
  return text;
}

void RejectNulBytes(const std::string& text, const std::string& path, const std::string& what) {
  const std::size_t at = text.find('\0');
  if (at == std::string::npos) return;
  const int line =
      1 + static_cast<int>(std::count(text.begin(), text.begin() + static_cast<std::ptrdiff_t>(at), '\n'));
  const std::size_t line_start = text.rfind('\n', at);
  const std::size_t column = at - (line_start == std::string::npos ? 0 : line_start + 1) + 1;
  throw Error(path, line, "", "text without NUL bytes (" + what + ")",
              "a NUL byte at column " + std::to_string(column) + " (a binary file?)");
}

}  // namespace cdpm::internal
