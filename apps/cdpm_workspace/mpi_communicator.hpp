#pragma once
// cdpm::Communicator over MPI_COMM_WORLD (built only when CMake finds MPI). MPI stays in the
// app: the library knows only the Communicator interface.
#include <vector>

#include "cdpm/workspace/study.hpp"

namespace cdpm_workspace {

/// Initialises MPI on construction (MPI_Init) and finalises it on destruction.
class MpiSession {
 public:
  MpiSession(int* argc, char*** argv);
  ~MpiSession();
  MpiSession(const MpiSession&) = delete;
  MpiSession& operator=(const MpiSession&) = delete;
  /// Ends every rank at once (an error seen by some ranks only).
  [[noreturn]] static void Abort(int code);
};

class MpiCommunicator : public cdpm::Communicator {
 public:
  MpiCommunicator();
  int rank() const override { return rank_; }
  int size() const override { return size_; }
  void Gather(const void* data, std::size_t bytes, std::vector<char>& out) override;

 private:
  int rank_ = 0, size_ = 1;
};

}  // namespace cdpm_workspace
