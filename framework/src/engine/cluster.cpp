#include "engine/cluster.hpp"

#include <cstdlib>

#ifdef FLEXLOC_HAVE_MPI
// The C API only: the deprecated C++ bindings would need libmpi_cxx.
#define OMPI_SKIP_MPICXX 1
#define MPICH_SKIP_MPICXX 1
#include <mpi.h>
#endif

namespace flexloc::engine {

bool built_with_mpi() {
#ifdef FLEXLOC_HAVE_MPI
    return true;
#else
    return false;
#endif
}

Cluster& Cluster::instance() {
    static Cluster cluster;
    return cluster;
}

Cluster::Cluster() {
#ifdef FLEXLOC_HAVE_MPI
    // Open MPI sets OMPI_COMM_WORLD_SIZE in every process it launches; other launchers (PMI) set
    // PMI_SIZE. A plain start is serial without touching MPI.
    if (std::getenv("OMPI_COMM_WORLD_SIZE") || std::getenv("PMI_SIZE") || std::getenv("PMIX_RANK")) {
        int initialized = 0;
        MPI_Initialized(&initialized);
        if (!initialized) MPI_Init(nullptr, nullptr);
        MPI_Comm_rank(MPI_COMM_WORLD, &rank_);
        MPI_Comm_size(MPI_COMM_WORLD, &size_);
        mpi_ = true;
    }
#endif
}

std::string Cluster::gather_text(const std::string& text) const {
    if (!mpi_) return text;
#ifdef FLEXLOC_HAVE_MPI
    int length = static_cast<int>(text.size());
    std::vector<int> lengths(static_cast<size_t>(size_)), offsets(static_cast<size_t>(size_));
    MPI_Gather(&length, 1, MPI_INT, lengths.data(), 1, MPI_INT, 0, MPI_COMM_WORLD);
    std::string all;
    if (root()) {
        int total = 0;
        for (int r = 0; r < size_; ++r) {
            offsets[r] = total;
            total += lengths[r];
        }
        all.resize(static_cast<size_t>(total));
    }
    MPI_Gatherv(text.data(), length, MPI_CHAR, all.data(), lengths.data(), offsets.data(), MPI_CHAR, 0, MPI_COMM_WORLD);
    return all;
#else
    return text;
#endif
}

void Cluster::broadcast(std::vector<std::int64_t>& values) const {
    if (!mpi_) return;
#ifdef FLEXLOC_HAVE_MPI
    long long n = static_cast<long long>(values.size());
    MPI_Bcast(&n, 1, MPI_LONG_LONG, 0, MPI_COMM_WORLD);
    values.resize(static_cast<size_t>(n));
    MPI_Bcast(values.data(), static_cast<int>(n), MPI_INT64_T, 0, MPI_COMM_WORLD);
#endif
}

void Cluster::broadcast(std::string& text) const {
    if (!mpi_) return;
#ifdef FLEXLOC_HAVE_MPI
    long long n = static_cast<long long>(text.size());
    MPI_Bcast(&n, 1, MPI_LONG_LONG, 0, MPI_COMM_WORLD);
    text.resize(static_cast<size_t>(n));
    MPI_Bcast(text.data(), static_cast<int>(n), MPI_CHAR, 0, MPI_COMM_WORLD);
#endif
}

bool Cluster::all_ok(bool ok) const {
    if (!mpi_) return ok;
#ifdef FLEXLOC_HAVE_MPI
    int mine = ok ? 1 : 0, all = 0;
    MPI_Allreduce(&mine, &all, 1, MPI_INT, MPI_MIN, MPI_COMM_WORLD);
    return all == 1;
#else
    return ok;
#endif
}

void Cluster::finalize() {
#ifdef FLEXLOC_HAVE_MPI
    if (mpi_) {
        int finalized = 0;
        MPI_Finalized(&finalized);
        if (!finalized) MPI_Finalize();
    }
#endif
    mpi_ = false;
}

void Cluster::abort(int code) const {
#ifdef FLEXLOC_HAVE_MPI
    if (mpi_) MPI_Abort(MPI_COMM_WORLD, code);
#endif
    (void)code;
}

}  // namespace flexloc::engine
