#include "mpi_communicator.hpp"

#include <cstdlib>
#include <limits>

#include <mpi.h>

#include "cdpm/core/error.hpp"

namespace cdpm_workspace {

MpiSession::MpiSession(int* argc, char*** argv) { MPI_Init(argc, argv); }

MpiSession::~MpiSession() { MPI_Finalize(); }

void MpiSession::Abort(int code) {
  MPI_Abort(MPI_COMM_WORLD, code);
  std::exit(code);
}

MpiCommunicator::MpiCommunicator() {
  MPI_Comm_rank(MPI_COMM_WORLD, &rank_);
  MPI_Comm_size(MPI_COMM_WORLD, &size_);
}

void MpiCommunicator::Gather(const void* data, std::size_t bytes, std::vector<char>& out) {
  // Byte counts are ints in MPI: blocks are kept well below 2 GB (StudyOptions::block).
  CDPM_DEMAND(bytes <= static_cast<std::size_t>(std::numeric_limits<int>::max()), "MPI message too large");
  const int mine = static_cast<int>(bytes);
  std::vector<int> counts(rank_ == 0 ? static_cast<std::size_t>(size_) : 0), offsets;
  MPI_Gather(&mine, 1, MPI_INT, counts.data(), 1, MPI_INT, 0, MPI_COMM_WORLD);
  if (rank_ == 0) {
    offsets.resize(counts.size());
    long long total = 0;
    for (std::size_t r = 0; r < counts.size(); ++r) {
      offsets[r] = static_cast<int>(total);
      total += counts[r];
    }
    CDPM_DEMAND(total <= std::numeric_limits<int>::max(), "MPI gather too large");
    out.resize(static_cast<std::size_t>(total));
  } else {
    out.clear();
  }
  MPI_Gatherv(data, mine, MPI_BYTE, out.data(), counts.data(), offsets.data(), MPI_BYTE, 0, MPI_COMM_WORLD);
}

}  // namespace cdpm_workspace
