// flexloc engine: the processes of one command. Under `mpirun` (Open MPI) every rank runs the
// same command, takes its share of the points and sends its results to rank 0, which alone reads
// and writes files. Without MPI support, or when not started by mpirun, this is one process.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

namespace flexloc::engine {

class Cluster {
public:
    /// Initializes MPI when the process was launched by mpirun (and flexloc was built with MPI);
    /// a plain start does not touch MPI, so the serial path has no MPI start-up cost.
    static Cluster& instance();
    int rank() const { return rank_; }
    int size() const { return size_; }
    bool root() const { return rank_ == 0; }
    bool distributed() const { return size_ > 1; }

    /// Every rank's `text`, concatenated in rank order, on rank 0 (empty elsewhere).
    std::string gather_text(const std::string& text) const;
    /// Rank 0's values on every rank.
    void broadcast(std::vector<std::int64_t>& values) const;
    void broadcast(std::string& text) const;
    /// Logical AND of `ok` over the ranks (every rank learns whether all succeeded).
    bool all_ok(bool ok) const;
    /// Ends MPI (called once at exit); a no-op without MPI.
    void finalize();
    /// Stops every rank after a failure on one (MPI_Abort); returns normally without MPI.
    void abort(int code) const;

private:
    Cluster();
    int rank_ = 0, size_ = 1;
    bool mpi_ = false;
};

/// True when this binary was built with MPI support.
bool built_with_mpi();

}  // namespace flexloc::engine
