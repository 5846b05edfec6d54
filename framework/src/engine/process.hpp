// Process-wide settings for flexloc's numerics, applied once at start-up by the CLI and the
// benchmarks (so that both measure the same thing).
#pragma once

namespace flexloc::engine {

/// - OpenBLAS on one thread: flexloc's dense matrices are small (tens to hundreds of states);
///   parallelism belongs to sweeps and multi-starts.
/// - glibc malloc keeps freed blocks of up to 32 MiB in the heap instead of returning them to the
///   kernel: an evaluation allocates and frees the same few-hundred-kB matrices hundreds of times,
///   and with the default thresholds each one is a fresh mmap whose pages fault in again (measured:
///   plate_6_2 evaluation with gradient 54 ms -> 33 ms CPU, docs/performance.md).
void tune_process();

}  // namespace flexloc::engine
