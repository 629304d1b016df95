#pragma once
/// @file
/// The one way the tools write an output file (docs/guarantees.md): the text goes to a
/// temporary file in the same directory (PATH.tmp), which is flushed, checked, fsync'ed and
/// renamed over PATH; the directory is then fsync'ed. Any failure (a full disk, an I/O error,
/// a directory where the file should be) throws cdpm::Error with category kIo naming the path
/// and the system's reason, and removes the temporary file. So an output either appears
/// complete or not at all, and an existing PATH is only ever replaced by a complete file.
///
/// Temporary files are registered while they exist: after InstallSignalCleanup() a SIGINT,
/// SIGTERM or SIGHUP removes them (async-signal-safe unlink) before the process dies of the
/// signal. Paths registered with RemoveOnSignal (outputs of a run that has not completed yet)
/// are removed too.

#include <cstddef>
#include <string>
#include <string_view>
#include <vector>

namespace cdpm {

/// Streams an output file through PATH.tmp. Nothing is visible at PATH until Commit().
/// Destroying the writer without Commit() (an exception, an early return) removes PATH.tmp.
class AtomicFileWriter {
 public:
  /// Creates PATH.tmp. @throws cdpm::Error (kIo) naming PATH.tmp and the reason.
  explicit AtomicFileWriter(std::string path);
  ~AtomicFileWriter();
  AtomicFileWriter(const AtomicFileWriter&) = delete;
  AtomicFileWriter& operator=(const AtomicFileWriter&) = delete;

  /// Appends text (buffered). @throws cdpm::Error (kIo) on a write error; PATH.tmp is removed.
  void Write(std::string_view text);
  /// Flush, fsync, close, rename to PATH, fsync the directory.
  /// @throws cdpm::Error (kIo) naming the path; PATH.tmp is removed and PATH left as it was.
  void Commit();

  const std::string& path() const { return path_; }
  const std::string& temp_path() const { return tmp_; }

 private:
  void Flush();
  [[noreturn]] void Fail(const std::string& what, int err);

  std::string path_, tmp_;
  std::string buffer_;
  int fd_ = -1;
  int slot_ = -1;  // signal-cleanup registration of tmp_
};

/// Writes text to path atomically (AtomicFileWriter in one call). @throws cdpm::Error (kIo).
void WriteFileAtomically(const std::string& path, std::string_view text);

/// Makes sure `dir` can take a tool's outputs before any work is done: creates it (and its
/// parents) when missing, then creates and removes a probe file in it.
/// @throws cdpm::Error (kBadInput) naming the directory and the reason: a file of that name, a
///   read-only or otherwise unwritable directory. `what` names the role in the message
///   (e.g. "an output directory").
void PrepareOutputDirectory(const std::string& dir, const std::string& what = "a writable output directory");

/// Checks that `path` can be written as a file before any work is done: it is not a directory,
/// its directory exists and is writable (probe file). Existing files are fine (they are
/// replaced on success). @throws cdpm::Error (kBadInput) naming the path and the reason.
void CheckOutputFile(const std::string& path, const std::string& what = "a writable output file");

/// Removes the outputs a tool writes from `dir` before a new run (and their .tmp files):
/// files named exactly as in `names`, and files whose name starts with a prefix in `prefixes`
/// and ends with `suffix`. Nothing else is touched; a directory of such a name is not removed.
/// @throws cdpm::Error (kIo) when one of them cannot be removed.
void RemoveStaleOutputs(const std::string& dir, const std::vector<std::string>& names,
                        const std::vector<std::string>& prefixes = {}, const std::string& suffix = "");

/// Installs handlers for SIGINT, SIGTERM and SIGHUP that remove the registered temporary files
/// (and RemoveOnSignal paths), restore the default action and re-raise the signal, so the
/// process still ends as killed by it (shell status 128 + signal). Idempotent.
void InstallSignalCleanup();

/// While alive, `path` is removed if the process is killed by a signal InstallSignalCleanup()
/// handles: for the outputs of a run that has not completed yet. At most 64 paths are
/// registered at a time (temporary files included); beyond that a path is not registered.
class RemoveOnSignal {
 public:
  explicit RemoveOnSignal(const std::string& path);
  ~RemoveOnSignal();
  RemoveOnSignal(RemoveOnSignal&& other) noexcept : slot_(other.slot_) { other.slot_ = -1; }
  RemoveOnSignal(const RemoveOnSignal&) = delete;
  RemoveOnSignal& operator=(const RemoveOnSignal&) = delete;
  RemoveOnSignal& operator=(RemoveOnSignal&&) = delete;

 private:
  int slot_ = -1;
};

namespace testing {
/// Fault injection for tests: after `bytes` more bytes written through AtomicFileWriter (in
/// total, all writers), writes fail with ENOSPC as on a full disk. A negative value turns the
/// fault off (the default).
void SetDiskBudget(long long bytes);
/// Number of paths currently registered for removal on a signal (temporary files included).
int RegisteredSignalPaths();
}  // namespace testing

}  // namespace cdpm
