// Turning SLICOT/LAPACK argument errors into flexloc exceptions (library flexloc_xerbla).
//
// This file is its own small shared library, linked by every SLICOT consumer (through the
// flexloc_slicot interface target) *before* SLICOT and LAPACK: the dynamic linker binds
// libslicot's and LAPACK's calls of xerbla_ to the first definition in load order, and
// OpenBLAS exports its own. Inside flexloc_core it lost to OpenBLAS whenever an executable
// listed LAPACK before flexloc_core (test_control.cpp checks which one is active).
//
// LAPACK's reference xerbla_ prints and STOPs the process; OpenBLAS's prints and returns. Ours
// records the report per thread and returns, so the routine exits with INFO < 0 (LAPACK and
// SLICOT always RETURN right after calling XERBLA) and check_arguments() throws from C++ code.
// We deliberately do not throw from inside xerbla_: that would unwind through Fortran frames.
#include "core/slicot.hpp"

#include "flexloc/errors.hpp"

#include <fmt/format.h>

#include <algorithm>

namespace {

struct ArgumentReport {
    bool reported = false;
    char routine[16] = {};  // Fortran routine names are at most 6 characters (padded with blanks)
    int argument = 0;
};

thread_local ArgumentReport last_report;

std::string trimmed_routine(const ArgumentReport& report) {
    std::string name(report.routine);
    while (!name.empty() && name.back() == ' ') name.pop_back();
    return name;
}

}  // namespace

extern "C" void xerbla_(const char* srname, const flexloc::slicot::fortran_int* info,
                        flexloc::slicot::fortran_charlen srname_len) {
    last_report.reported = true;
    const std::size_t length = std::min<std::size_t>(srname_len, sizeof(last_report.routine) - 1);
    std::copy_n(srname, length, last_report.routine);
    last_report.routine[length] = '\0';
    last_report.argument = info ? *info : 0;
}

namespace flexloc::slicot {

void clear_argument_error() { last_report = ArgumentReport{}; }

std::string last_argument_error() {
    if (!last_report.reported) return {};
    return fmt::format("{} argument {}", trimmed_routine(last_report), last_report.argument);
}

void check_arguments(const char* routine, fortran_int info) {
    const ArgumentReport report = last_report;
    last_report = ArgumentReport{};
    if (info >= 0 && !report.reported) return;
    std::string message = fmt::format("{}: illegal argument", routine);
    if (info < 0) message += fmt::format(" {} (INFO = {})", -info, info);
    if (report.reported)
        message += fmt::format("; xerbla_ reported {} argument {}", trimmed_routine(report), report.argument);
    throw NumericalError("slicot_bad_argument", message);
}

}  // namespace flexloc::slicot
