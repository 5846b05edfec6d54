// Closed-loop H2^2 for a block upper-triangular state matrix (see control.hpp).
#include "flexloc/control.hpp"
#include "flexloc/errors.hpp"

#include <Eigen/Eigenvalues>
#include <fmt/format.h>

#include <cmath>
#include <cstddef>
#include <limits>

extern "C" void dtrsyl_(const char* trana, const char* tranb, const int* isgn, const int* m, const int* n, const double* a,
                        const int* lda, const double* b, const int* ldb, double* c, const int* ldc, double* scale, int* info,
                        std::size_t, std::size_t);

namespace flexloc::control {

namespace {

struct Schur {
    Mat T, U;  // A = U T U', T quasi-upper-triangular
    double abscissa = 0.0;
};

Schur schur_of(const Mat& A) {
    Eigen::RealSchur<Mat> rs(A, true);
    if (rs.info() != Eigen::Success)
        throw NumericalError("eigenvalues_failed", "h2_squared_block_triangular: the QR algorithm failed");
    Schur s{rs.matrixT(), rs.matrixU(), -std::numeric_limits<double>::infinity()};
    const long n = A.rows();
    for (long i = 0; i < n; ++i) {
        if (i + 1 < n && s.T(i + 1, i) != 0.0) {  // 2x2 block: a complex pair with real part (a + d) / 2
            s.abscissa = std::max(s.abscissa, 0.5 * (s.T(i, i) + s.T(i + 1, i + 1)));
            ++i;
        } else {
            s.abscissa = std::max(s.abscissa, s.T(i, i));
        }
    }
    return s;
}

// X with P X + X Q' = R (transposed = false) or P' X + X Q = R (transposed = true), P = Up Tp Up',
// Q = Uq Tq Uq', solved on the Schur forms by DTRSYL.
Mat sylvester(const Schur& p, const Schur& q, const Mat& R, bool transposed) {
    Mat Y = p.U.transpose() * R * q.U;
    const int m = static_cast<int>(Y.rows()), n = static_cast<int>(Y.cols()), isgn = 1;
    double scale = 1.0;
    int info = 0;
    const char ta = transposed ? 'T' : 'N', tb = transposed ? 'N' : 'T';
    dtrsyl_(&ta, &tb, &isgn, &m, &n, p.T.data(), &m, q.T.data(), &n, Y.data(), &m, &scale, &info, 1, 1);
    if (info < 0) throw Error(fmt::format("h2_squared_block_triangular: DTRSYL argument {} is invalid", -info));
    if (info == 1 || !(scale > 0.0))
        throw NumericalError("lyapunov_singular", "h2_squared_block_triangular: the block equations are (nearly) singular");
    return p.U * (Y / scale) * q.U.transpose();
}

}  // namespace

H2Result h2_squared_block_triangular(const Mat& A11, const Mat& A12, const Mat& A22, const Mat& B, const Mat& C,
                                     const std::vector<Mat>& dA, const std::vector<Mat>& dB, const std::vector<Mat>& dC) {
    const long n1 = A11.rows(), n2 = A22.rows(), n = n1 + n2;
    if (A12.rows() != n1 || A12.cols() != n2 || B.rows() != n || C.cols() != n)
        throw Error("h2_squared_block_triangular: inconsistent block sizes");
    if (!A11.allFinite() || !A12.allFinite() || !A22.allFinite() || !B.allFinite() || !C.allFinite())
        throw NumericalError("non_finite_input", "h2_squared_block_triangular: non-finite input");
    const Schur s1 = schur_of(A11), s2 = schur_of(A22);
    H2Result r;
    r.spectral_abscissa = std::max(s1.abscissa, s2.abscissa);
    const double size = std::max({1.0, A11.norm(), A22.norm()});
    if (!(r.spectral_abscissa < -100.0 * std::numeric_limits<double>::epsilon() * size))
        throw NumericalError("closed_loop_unstable",
                             fmt::format("h2_squared_block_triangular: A is not stable, max Re(lambda) = {:.6g}",
                                         r.spectral_abscissa));
    const Mat B1 = B.topRows(n1), B2 = B.bottomRows(n2);
    const Mat C1 = C.leftCols(n1), C2 = C.rightCols(n2);
    // A L + L A' + B B' = 0, block by block from the bottom right.
    const Mat L22 = sylvester(s2, s2, -(B2 * B2.transpose()), false);
    const Mat L12 = sylvester(s1, s2, -(A12 * L22 + B1 * B2.transpose()), false);
    Mat rhs11 = -(A12 * L12.transpose() + L12 * A12.transpose() + B1 * B1.transpose());
    const Mat L11 = sylvester(s1, s1, 0.5 * (rhs11 + rhs11.transpose()), false);
    // A' L_o + L_o A + C' C = 0, block by block from the top left.
    const Mat O11 = sylvester(s1, s1, -(C1.transpose() * C1), true);
    const Mat O12 = sylvester(s1, s2, -(O11 * A12 + C1.transpose() * C2), true);
    Mat rhs22 = -(A12.transpose() * O12 + O12.transpose() * A12 + C2.transpose() * C2);
    const Mat O22 = sylvester(s2, s2, 0.5 * (rhs22 + rhs22.transpose()), true);
    r.Lc.resize(n, n);
    r.Lc << 0.5 * (L11 + L11.transpose()), L12, L12.transpose(), 0.5 * (L22 + L22.transpose());
    r.Lo.resize(n, n);
    r.Lo << 0.5 * (O11 + O11.transpose()), O12, O12.transpose(), 0.5 * (O22 + O22.transpose());
    if (!r.Lc.allFinite() || !r.Lo.allFinite())
        throw NumericalError("lyapunov_singular", "h2_squared_block_triangular: a Gramian is not finite");
    const Mat C_Lc = C * r.Lc;
    r.J = C_Lc.cwiseProduct(C).sum();
    // dJ = 2 <dA, L_o L_c> + 2 <dB, L_o B> + 2 <dC, C L_c> (the adjoint formula of h2_squared).
    const std::size_t nd = std::max({dA.size(), dB.size(), dC.size()});
    r.gradient = Vec::Zero(static_cast<Eigen::Index>(nd));
    if (nd == 0) return r;
    const Mat Lo_Lc = r.Lo * r.Lc, Lo_B = r.Lo * B;
    for (std::size_t k = 0; k < nd; ++k) {
        double d = 0.0;
        if (k < dA.size() && dA[k].size()) d += dA[k].cwiseProduct(Lo_Lc).sum();
        if (k < dB.size() && dB[k].size()) d += dB[k].cwiseProduct(Lo_B).sum();
        if (k < dC.size() && dC[k].size()) d += dC[k].cwiseProduct(C_Lc).sum();
        r.gradient[static_cast<Eigen::Index>(k)] = 2.0 * d;
    }
    return r;
}

}  // namespace flexloc::control
