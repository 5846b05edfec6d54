#include "engine/process.hpp"

#include <cstdlib>  // defines __GLIBC__ on glibc
#if defined(__GLIBC__)
#include <malloc.h>
#endif

// Weak, so another BLAS links fine.
extern "C" void openblas_set_num_threads(int) __attribute__((weak));

namespace flexloc::engine {

void tune_process() {
    if (openblas_set_num_threads) openblas_set_num_threads(1);
#if defined(__GLIBC__)
    mallopt(M_MMAP_THRESHOLD, 32 << 20);  // the largest value glibc accepts on 64-bit
    mallopt(M_TRIM_THRESHOLD, 256 << 20);
#endif
}

}  // namespace flexloc::engine
