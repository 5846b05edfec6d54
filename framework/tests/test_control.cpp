// Spectral abscissa and H-infinity norm (core/control.cpp) against analytic values and dense
// frequency sweeps; SLICOT argument errors reach flexloc as exceptions.
#include "flexloc/control.hpp"
#include "flexloc/errors.hpp"

#include "control_reference.hpp"
#include "core/slicot.hpp"

#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>

#include <cmath>
#include <complex>
#include <functional>
#include <random>
#include <string>
#include <vector>

namespace {

using namespace flexloc::test_support;  // Mat, Vec, ClosedLoop, NumericalError, control

TEST(SpectralAbscissa, KnownEigenvalues) {
    Mat A(3, 3);
    A << -1, 2, 0, -2, -1, 0, 0, 0, -3;  // -1 +- 2j, -3
    EXPECT_NEAR(control::spectral_abscissa(A), -1.0, 1e-14);
}

TEST(HinfNorm, FirstOrderSystemAnalyticValue) {
    // c b / (s - a) peaks at w = 0 with |G(0)| = c b / (-a); with D = d > 0 it is c b / (-a) + d.
    const Mat A = Mat::Constant(1, 1, -2.0), B = Mat::Constant(1, 1, 3.0), C = Mat::Constant(1, 1, 1.0);
    EXPECT_NEAR(control::hinf_norm(A, B, C, Mat()), 1.5, 1.5e-9);
    EXPECT_NEAR(control::hinf_norm(A, B, C, Mat::Constant(1, 1, 0.25)), 1.75, 1.75e-9);
}

TEST(HinfNorm, LightlyDampedTwoModeSystemAgainstDenseSweep) {
    // Two inputs, two rate outputs, zeta = 0.005: the peak sits at the first resonance.
    Mat input(2, 2), output(2, 2);
    input << 1.0, 0.3, 0.5, -0.8;
    output << 0.9, 0.4, -0.2, 1.1;
    const ModalSystem s = modal_system({1.0, 3.0}, 0.005, input, output);
    const double norm = control::hinf_norm(s.A, s.B, s.C, Mat());

    double sweep_peak = 0.0, peak_frequency = 0.0;
    const int points = 200000;
    for (int k = 0; k <= points; ++k) {
        const double w = std::pow(10.0, -1.0 + 2.0 * k / points);  // 0.1 .. 10, dw/w = 2.3e-5
        const double gain = gain_at(s.A, s.B, s.C, Mat(), w);
        if (gain > sweep_peak) {
            sweep_peak = gain;
            peak_frequency = w;
        }
    }
    EXPECT_LE(sweep_peak, norm * (1.0 + 1e-9));  // the norm is an upper bound of every sample
    EXPECT_GE(sweep_peak, norm * (1.0 - 1e-4));  // and the sweep resolves the peak closely
    EXPECT_NEAR(peak_frequency, 1.0, 0.01);
}

TEST(HinfNorm, UnstableSystemIsRefused) {
    expect_numerical_error([&] { control::hinf_norm(Mat::Constant(1, 1, 0.5), Mat::Ones(1, 1), Mat::Ones(1, 1), Mat()); },
                           "unstable_system");
}

// ---- H2 and its gradient -------------------------------------------------------------------

TEST(Slicot, IllegalArgumentIsAnExceptionNotAnExit) {
    // Call SB03MD directly with LDA < N (argument 7): SLICOT calls XERBLA, which must reach
    // flexloc's override (a reference LAPACK xerbla_ would stop the process).
    const flexloc::slicot::fortran_int n = 3, lda = 1, ldu = 3, ldc = 3, ldwork = 100;
    double a[9] = {}, u[9] = {}, c[9] = {}, wr[3], wi[3], dwork[100];
    double scale = 0, sep = 0, ferr = 0;
    flexloc::slicot::fortran_int iwork = 0, info = 0;
    flexloc::slicot::clear_argument_error();
    sb03md_("C", "X", "N", "T", &n, a, &lda, u, &ldu, c, &ldc, &scale, &sep, &ferr, wr, wi, &iwork, dwork, &ldwork,
            &info, 1, 1, 1, 1);
    EXPECT_EQ(info, -7);
    EXPECT_EQ(flexloc::slicot::last_argument_error(), "SB03MD argument 7");
    expect_numerical_error([&] { flexloc::slicot::check_arguments("SB03MD", info); }, "slicot_bad_argument",
                           "argument 7");
    EXPECT_EQ(flexloc::slicot::last_argument_error(), "");  // check_arguments consumed the report
}

}  // namespace
