#include "fe_common/modal_analysis.hpp"

#include "flexloc/errors.hpp"

#include <Eigen/Eigenvalues>
#include <Eigen/SparseCholesky>
#include <Eigen/SparseLU>
#include <Spectra/MatOp/SparseSymMatProd.h>
#include <Spectra/SymGEigsShiftSolver.h>
#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <numeric>
#include <vector>

// LAPACK (lower triangles): Cholesky factor, reduction of a symmetric-definite pencil to standard
// form, eigenpairs of a symmetric matrix by MRRR (a subset by index), triangular solves (BLAS).
extern "C" {
void dpotrf_(const char* uplo, const int* n, double* a, const int* lda, int* info, std::size_t uplo_len);
void dsygst_(const int* itype, const char* uplo, const int* n, double* a, const int* lda, const double* b,
             const int* ldb, int* info, std::size_t uplo_len);
void dsyevr_(const char* jobz, const char* range, const char* uplo, const int* n, double* a, const int* lda,
             const double* vl, const double* vu, const int* il, const int* iu, const double* abstol, int* m, double* w,
             double* z, const int* ldz, int* isuppz, double* work, const int* lwork, int* iwork, const int* liwork,
             int* info, std::size_t jobz_len, std::size_t range_len, std::size_t uplo_len);
void dtrsm_(const char* side, const char* uplo, const char* transa, const char* diag, const int* m, const int* n,
            const double* alpha, const double* a, const int* lda, double* b, const int* ldb, std::size_t side_len,
            std::size_t uplo_len, std::size_t transa_len, std::size_t diag_len);
}

namespace flexloc::fe {

namespace {

// Below this ratio of the smallest to the largest pivot of K - sigma M, K counts as singular (rigid-body
// modes) and the eigensolvers shift to sigma < 0.
constexpr double kSmallestPivot = 1e-13;

// A := its lower Cholesky factor L (A = L L'); false when A is not numerically positive definite.
bool lapack_cholesky(Mat& A) {
    const int n = static_cast<int>(A.rows());
    int info = 0;
    dpotrf_("L", &n, A.data(), &n, &info, 1);
    if (info != 0) return false;
    const Vec pivots = A.diagonal().cwiseAbs2();
    return pivots.minCoeff() > kSmallestPivot * pivots.maxCoeff();
}

// A := L^-1 A L^-T (lower triangle) for the Cholesky factor L of lapack_cholesky.
void lapack_reduce_to_standard(Mat& A, const Mat& L) {
    const int n = static_cast<int>(A.rows()), itype = 1;
    int info = 0;
    dsygst_(&itype, "L", &n, A.data(), &n, L.data(), &n, &info, 1);
    if (info != 0) throw NumericalError("eigen_solver_failed", fmt::format("LAPACK DSYGST failed (info {})", info));
}

// The `count` largest eigenvalues of the symmetric A (lower triangle; A is destroyed), ascending,
// and their orthonormal eigenvectors.
void lapack_top_eigenpairs(Mat& A, int count, Vec& values, Mat& vectors) {
    const int n = static_cast<int>(A.rows()), il = n - count + 1, iu = n;
    const double vl = 0.0, vu = 0.0, abstol = 0.0;
    const char* range = count == n ? "A" : "I";
    int found = 0, info = 0, lwork = -1, liwork = -1, iwork_size = 0;
    double work_size = 0.0;
    Vec w(n);
    vectors.resize(n, count);
    std::vector<int> isuppz(2 * static_cast<std::size_t>(n));
    dsyevr_("V", range, "L", &n, A.data(), &n, &vl, &vu, &il, &iu, &abstol, &found, w.data(), vectors.data(), &n,
            isuppz.data(), &work_size, &lwork, &iwork_size, &liwork, &info, 1, 1, 1);
    lwork = static_cast<int>(work_size);
    liwork = iwork_size;
    std::vector<double> work(static_cast<std::size_t>(std::max(lwork, 1)));
    std::vector<int> iwork(static_cast<std::size_t>(std::max(liwork, 1)));
    dsyevr_("V", range, "L", &n, A.data(), &n, &vl, &vu, &il, &iu, &abstol, &found, w.data(), vectors.data(), &n,
            isuppz.data(), work.data(), &lwork, iwork.data(), &liwork, &info, 1, 1, 1);
    if (info != 0 || found != count)
        throw NumericalError("eigen_solver_failed",
                             fmt::format("LAPACK DSYEVR failed (info {}, {} of {} eigenpairs)", info, found, count));
    values = w.head(count);
}

// X := L^-1 X, or L^-T X when `transposed`, for the lower triangular L.
void lapack_triangular_solve(const Mat& L, bool transposed, Mat& X) {
    const int n = static_cast<int>(L.rows()), columns = static_cast<int>(X.cols());
    const double one = 1.0;
    if (columns == 0) return;
    dtrsm_("L", "L", transposed ? "T" : "N", "N", &n, &columns, &one, L.data(), &n, X.data(), &n, 1, 1, 1, 1);
}

// Fixes the arbitrary sign of each mode: reference' phi > 0 (see FeSystem::sign_reference).
void fix_signs(Mat& phi, const Vec& reference) {
    for (Eigen::Index r = 0; r < phi.cols(); ++r)
        if (reference.dot(phi.col(r)) < 0.0) phi.col(r) *= -1.0;
}

// A run of (nearly) repeated eigenvalues among the retained modes: modes [begin, end), 0-based.
struct Cluster {
    int begin = 0, end = 0;
    std::string text;  ///< "modes 7 and 8 (37.02 and 37.02 rad/s, relative gap 3.1e-16)"
};

std::string describe_cluster(const Vec& lambda, int begin, int end) {
    const double lo = lambda(begin), hi = lambda(end - 1);
    const double gap = std::abs(hi - lo) / std::max({std::abs(lo), std::abs(hi), 1e-300});
    std::string names, freqs;
    for (int r = begin; r < end; ++r) {
        const char* sep = r == begin ? "" : (r + 1 == end ? " and " : ", ");
        names += fmt::format("{}{}", sep, r + 1);
        freqs += fmt::format("{}{:.9g}", sep, std::sqrt(std::max(0.0, lambda(r))));
    }
    return fmt::format("modes {} ({} rad/s, relative gap {:.2e})", names, freqs, gap);
}

// Runs of eigenvalues whose neighbours differ by at most `tolerance` relative, among modes 0..count-1.
// A run that continues past the last retained mode makes the retained set itself ambiguous: refused.
std::vector<Cluster> find_clusters(const Vec& lambda, int count, double tolerance) {
    auto close = [&](int r) {
        const double scale = std::max(std::abs(lambda(r + 1)), std::abs(lambda(r)));
        return scale > 0 && std::abs(lambda(r + 1) - lambda(r)) <= tolerance * scale;
    };
    std::vector<Cluster> clusters;
    for (int r = 0; r < count;) {
        int end = r + 1;
        while (end < lambda.size() && close(end - 1)) ++end;
        if (end > count)
            throw NumericalError("repeated_eigenvalues",
                                 fmt::format("{} have (nearly) the same frequency and the model keeps only the first {}: "
                                             "the retained modes are not unique, so the modal plant has no derivative "
                                             "at this design; keep {} or {} modes",
                                             describe_cluster(lambda, r, end), count, r, end));
        if (end - r > 1) clusters.push_back({r, end, describe_cluster(lambda, r, end)});
        r = end;
    }
    return clusters;
}

void refuse_repeated(const Cluster& c) {
    throw NumericalError(
        "repeated_eigenvalues",
        fmt::format("{} have (nearly) the same frequency: their individual mode shapes are not unique, so neither "
                    "are the modal participations nor their derivatives at this design. J is differentiable here only "
                    "if it is invariant to a rotation of these modes (exact Riccati solutions, e.g. coprime_exact): "
                    "then set structure.repeated_modes = \"degenerate_pair\". Controllers built mode by mode "
                    "(diagonal Gramians and AREs, (4.61)-(4.72): coprime_improved, coprime_hiramoto, "
                    "low_authority_hinf) depend on the basis, so their J has a kink here; move a pair or a "
                    "disturbance off the symmetry line",
                    c.text));
}

// Degenerate-pair method: rotates the cluster's columns of phi to the common eigenvectors of
// G_k = Phi_c' (dK_k - lambda dM_k) Phi_c over all design variables k (the limits of the modes of
// x + t e_k as t -> 0; Sec. 5.5 and its refs. [68-71] for repeated roots). Generic weights combine
// the G_k into one symmetric matrix; each G_k must be diagonal in its eigenvectors.
void adapt_cluster_basis(Mat& phi, const Vec& lambda, const Cluster& c, const FeSystem& sys) {
    const int m = c.end - c.begin;
    const double lambda_mean = lambda.segment(c.begin, m).mean();
    const Mat block = phi.middleCols(c.begin, m);
    std::vector<Mat> G;
    Mat combined = Mat::Zero(m, m);
    for (std::size_t k = 0; k < sys.d_stiffness.size(); ++k) {
        Mat g = block.transpose() * (sys.d_stiffness[k] * block - lambda_mean * (sys.d_mass[k] * block));
        g = 0.5 * (g + g.transpose()).eval();
        const double size = g.norm();
        if (size > 0) combined += g / size * (1.0 + 0.6180339887 * static_cast<double>(k));
        G.push_back(std::move(g));
    }
    const Eigen::SelfAdjointEigenSolver<Mat> solver(combined);
    const Mat Q = solver.eigenvectors();
    for (std::size_t k = 0; k < G.size(); ++k) {
        Mat rotated = Q.transpose() * G[k] * Q;
        const double size = rotated.norm();
        rotated.diagonal().setZero();
        // 1e-6: an off-diagonal left out of dG shifts the derivatives of the cluster by as much (relative)
        if (rotated.norm() > 1e-6 * size)
            throw NumericalError(
                "repeated_eigenvalues",
                fmt::format("{} have (nearly) the same frequency and the design variables split them in different "
                            "bases (design variable {} leaves {:.1e} relative off the common diagonal): no single "
                            "basis of the degenerate modes serves every direction, so the plant has directional "
                            "derivatives only; move a pair or a disturbance off the symmetry line",
                            c.text, k + 1, rotated.norm() / size));
    }
    phi.middleCols(c.begin, m) = block * Q;
}

// Handles the clusters before derivatives are taken: refuse, or rotate them (degenerate pair);
// returns cluster_of[j] (the cluster index of mode j, -1 when alone) for the derivative formulas.
std::vector<int> prepare_clusters(Mat& phi, const Vec& lambda, int count, const FeSystem& sys,
                                  const ModalOptions& options, ModalResult& out) {
    const std::vector<Cluster> clusters = find_clusters(lambda, count, options.repeated_tolerance);
    std::vector<int> cluster_of(static_cast<std::size_t>(phi.cols()), -1);
    for (std::size_t i = 0; i < clusters.size(); ++i) {
        if (options.repeated == RepeatedModes::refuse) refuse_repeated(clusters[i]);
        adapt_cluster_basis(phi, lambda, clusters[i], sys);
        out.degenerate_clusters.push_back(clusters[i].text);
        for (int r = clusters[i].begin; r < clusters[i].end; ++r) cluster_of[static_cast<std::size_t>(r)] = static_cast<int>(i);
    }
    if (!clusters.empty()) fix_signs(phi, sys.sign_reference);
    return cluster_of;
}

// A shift sigma <= 0 that makes K - sigma M positive definite: 0, or for a structure with
// rigid-body modes (singular K) a small negative value.
double negative_shift(const FeSystem& sys) {
    const double ratio = sys.stiffness.diagonal().cwiseAbs().maxCoeff() / sys.mass.diagonal().cwiseAbs().maxCoeff();
    return -1e-8 * ratio;
}

// After a shift sigma < 0 (K not positive definite), modes at lambda ~ 0 (within 1e-6 of the shift;
// a positive definite but ill-conditioned K keeps lambda_1 >= ~1e-5 |sigma|) are rigid-body or
// mechanism motion, which the first modal form cannot use (it divides by omega): refused by name.
void refuse_zero_frequencies(const Vec& lambda, int N, double sigma, Eigen::Index n) {
    if (sigma == 0.0) return;
    int zero = 0;
    for (int r = 0; r < N; ++r)
        if (lambda(r) <= 1e-6 * std::abs(sigma)) ++zero;
    if (zero > 0)
        throw NumericalError("zero_frequency",
                             fmt::format("the {}-DOF model's stiffness matrix is singular: {} of the first {} modes have "
                                         "(nearly) zero frequency (rigid-body or mechanism motion), which the first "
                                         "modal form cannot use (it divides by omega): support the structure against "
                                         "rigid-body motion, or a material, geometry or coupling value of the config is "
                                         "out of scale (e.g. E = 1e-300 leaves no stiffness)",
                                         n, zero, N));
}

// Dense path through LAPACK on the inverted pencil M psi = mu (K - sigma M) psi, mu = 1 / (lambda - sigma):
// DPOTRF (K - sigma M = L L'), DSYGST (A = L^-1 M L^-T), DSYEVR (A = U diag(mu) U', mu ascending),
// psi = L^-T u. A dense symmetric eigensolver is accurate to eps * mu_max absolutely, which is
// relative accuracy for the low modes (largest mu), as with shift-invert Lanczos; on (K, M) itself
// it would be eps * lambda_max, i.e. eps * lambda_max / lambda_1 relative on the first mode.
// Mass-normalized modes phi_j = psi_j / sqrt(mu_j) (psi' M psi = diag(mu)).
// Derivatives by the full modal expansion (5.4) with the corrected (5.5) over all n modes (exact):
//   d phi_r = sum_{j not in r's cluster} phi_j phi_j' g_r / (lambda_r - lambda_j) - sum_{j in it} phi_j' dM phi_r / 2 phi_j,
//   g_r = (dK - lambda_r dM) phi_r. For the modes left out the terms are written with psi,
//   phi_j phi_j' / (lambda_r - lambda_j) = mu_r psi_j psi_j' / (mu_j - mu_r), which stays accurate as mu_j -> 0
//   (no 1 / sqrt(mu_j), and an error of eps * mu_1 in a small mu_j moves the term by eps mu_1 / mu_r relative).
ModalResult dense_path(const FeSystem& sys, int N, bool derivatives, const ModalOptions& options) {
    const int n = static_cast<int>(sys.stiffness.rows());
    Mat M = Mat(sys.mass);
    double sigma = 0.0;
    Mat L = Mat(sys.stiffness);
    if (!lapack_cholesky(L)) {
        sigma = negative_shift(sys);
        L = Mat(sys.stiffness) - sigma * M;
        if (!lapack_cholesky(L))
            throw NumericalError("eigen_solver_failed",
                                 "the dense eigensolver could not factorize K - sigma M (is M positive definite?)");
    }
    lapack_reduce_to_standard(M, L);  // M := L^-1 M L^-T
    // All n pairs for the expansion; without derivatives the top N + 1 (one more tells whether mode N
    // is separated from the modes left out).
    const int wanted = derivatives ? n : std::min(N + 1, n);
    Vec mu;
    Mat U;
    lapack_top_eigenpairs(M, wanted, mu, U);  // ascending mu: the highest mode first
    if (!(mu.minCoeff() > 0.0) || !mu.allFinite())
        throw NumericalError("eigen_solver_failed",
                             "the dense eigensolver returned a non-positive eigenvalue of the inverted pencil "
                             "(K - sigma M or M is numerically singular)");
    // lambda ascending (mu descending) and the retained modes psi = L^-T u, phi = psi / sqrt(mu).
    Vec lambda(wanted);
    for (int j = 0; j < wanted; ++j) lambda(j) = sigma + 1.0 / mu(wanted - 1 - j);
    refuse_zero_frequencies(lambda, N, sigma, n);
    Mat phi = U.rightCols(N).rowwise().reverse();
    lapack_triangular_solve(L, true, phi);
    // phi' M phi = 1 exactly up to rounding, not up to the eps * cond(L) of psi (K - sigma M with sigma < 0
    // has a condition number near 1e8)
    const Mat m_phi = sys.mass * phi;
    for (int r = 0; r < N; ++r) phi.col(r) /= std::sqrt(phi.col(r).dot(m_phi.col(r)));
    fix_signs(phi, sys.sign_reference);

    ModalResult out;
    const std::vector<int> cluster_of =
        derivatives ? prepare_clusters(phi, lambda, N, sys, options, out) : std::vector<int>(N, -1);
    out.omega = lambda.head(N).cwiseMax(0.0).cwiseSqrt();
    out.modes = phi;
    out.participation = out.modes.transpose() * sys.observation;
    if (!derivatives) return out;

    // The n - N modes left out are the first columns of U (smallest mu); their psi' x = u' (L^-1 x).
    const int rest = n - N;
    const auto U_rest = U.leftCols(rest);
    Mat W = sys.observation;
    lapack_triangular_solve(L, false, W);
    const Mat Q_rest = U_rest.transpose() * W;  // psi_j' C, j left out
    const std::size_t design_size = sys.d_stiffness.size();
    for (std::size_t k = 0; k < design_size; ++k) {
        const Mat dM_phi = sys.d_mass[k] * out.modes;
        Mat G = sys.d_stiffness[k] * out.modes - dM_phi * lambda.head(N).asDiagonal();  // g_r
        const Mat G_low = out.modes.transpose() * G;                                   // phi_j' g_r, j retained
        const Mat GM_low = out.modes.transpose() * dM_phi;                             // phi_j' dM phi_r
        lapack_triangular_solve(L, false, G);
        const Mat G_rest = U_rest.transpose() * G;  // psi_j' g_r, j left out
        Vec d_omega(N);
        Mat coefficients_low(N, N), coefficients_rest(rest, N);
        for (int r = 0; r < N; ++r) {
            d_omega(r) = G_low(r, r) / (2.0 * out.omega(r));
            for (int j = 0; j < N; ++j) {
                const bool same_cluster = j == r || (cluster_of[j] >= 0 && cluster_of[j] == cluster_of[r]);
                coefficients_low(j, r) = same_cluster ? -0.5 * GM_low(j, r) : G_low(j, r) / (lambda(r) - lambda(j));
            }
            const double mu_r = mu(wanted - 1 - r);
            for (int j = 0; j < rest; ++j) coefficients_rest(j, r) = mu_r * G_rest(j, r) / (mu(j) - mu_r);
        }
        out.d_omega.push_back(d_omega);
        Mat dp = coefficients_low.transpose() * out.participation + coefficients_rest.transpose() * Q_rest;
        if (!sys.d_observation.empty()) dp += out.modes.transpose() * sys.d_observation[k];
        out.d_participation.push_back(dp);
    }
    return out;
}

// Mode-shape derivatives of mode r of a degenerate cluster (basis already adapted): the part
// M-orthogonal to the cluster from the bordered system
//   [K - l_r M, M Phi_c; Phi_c' M, 0] [v; mu] = [f; 0],  f = -(dK - l_r dM) phi_r + dl_r M phi_r,
// which is nonsingular although K - l_r M is (nearly) singular on the cluster, plus the
// M-orthonormality part -phi_j' dM phi_r / 2 along each cluster mode j (the in-cluster rotation
// rate needs second derivatives; ModalOptions explains why it is left out).
Mat degenerate_mode_derivative(const FeSystem& sys, double lambda_r, const Mat& modes, const std::vector<int>& cluster_of,
                               int r, const Mat& rhs) {
    const Eigen::Index n = sys.stiffness.rows();
    std::vector<Eigen::Index> members;
    for (std::size_t j = 0; j < cluster_of.size(); ++j)
        if (cluster_of[j] == cluster_of[static_cast<std::size_t>(r)] && static_cast<Eigen::Index>(j) < modes.cols())
            members.push_back(static_cast<Eigen::Index>(j));
    const auto m = static_cast<Eigen::Index>(members.size());
    Mat m_phi_c(n, m);
    for (Eigen::Index i = 0; i < m; ++i) m_phi_c.col(i) = sys.mass * modes.col(members[static_cast<std::size_t>(i)]);
    Triplets t;
    const SparseMatrix A = sys.stiffness - lambda_r * sys.mass;
    for (Eigen::Index j = 0; j < A.outerSize(); ++j)
        for (SparseMatrix::InnerIterator it(A, j); it; ++it) t.emplace_back(it.row(), it.col(), it.value());
    for (Eigen::Index i = 0; i < m; ++i)
        for (Eigen::Index q = 0; q < n; ++q)
            if (m_phi_c(q, i) != 0.0) {
                t.emplace_back(q, n + i, m_phi_c(q, i));
                t.emplace_back(n + i, q, m_phi_c(q, i));
            }
    SparseMatrix bordered(n + m, n + m);
    bordered.setFromTriplets(t.begin(), t.end());
    Eigen::SparseLU<SparseMatrix> lu(bordered);
    if (lu.info() != Eigen::Success)
        throw NumericalError("eigen_solver_failed",
                             fmt::format("degenerate-pair method: the bordered system of mode {} is singular", r + 1));
    Mat full_rhs = Mat::Zero(n + m, rhs.cols());
    full_rhs.topRows(n) = rhs;
    const Mat v = lu.solve(full_rhs).topRows(n);
    Mat d_phi = v;
    for (std::size_t k = 0; k < sys.d_mass.size(); ++k)
        for (const Eigen::Index j : members) {
            const double c = -0.5 * modes.col(j).dot(sys.d_mass[k] * modes.col(r));
            d_phi.col(static_cast<Eigen::Index>(k)) += c * modes.col(j);
        }
    return d_phi;
}

// Shift-invert operator (K - sigma M)^-1 for Spectra through a sparse LDL' of the symmetric positive
// definite K - sigma M (one AMD ordering, no pivoting), in place of Spectra's SymShiftInvert, which
// factorizes with a general sparse LU. A factorization with a non-positive or relatively tiny pivot
// (singular K: rigid-body modes) is refused like SymShiftInvert's failure, so the caller shifts.
class CholeskyShiftInvert {
public:
    using Scalar = double;
    CholeskyShiftInvert(const SparseMatrix& K, const SparseMatrix& M) : K_(K), M_(M) {}
    Eigen::Index rows() const { return K_.rows(); }
    Eigen::Index cols() const { return K_.cols(); }
    void set_shift(double sigma) {
        if (factorized_ && sigma == shift_) return;  // the solver sets the shift the caller tried already
        factorized_ = false;
        ldlt_.compute(SparseMatrix(K_ - sigma * M_));
        if (ldlt_.info() != Eigen::Success || !(ldlt_.vectorD().minCoeff() > kSmallestPivot * ldlt_.vectorD().maxCoeff()))
            throw std::invalid_argument("K - sigma M is not numerically positive definite");
        factorized_ = true;
        shift_ = sigma;
    }
    void perform_op(const double* x_in, double* y_out) const {
        Eigen::Map<Vec>(y_out, rows()) = ldlt_.solve(Eigen::Map<const Vec>(x_in, rows()));
    }

private:
    const SparseMatrix& K_;
    const SparseMatrix& M_;
    Eigen::SimplicialLDLT<SparseMatrix> ldlt_;
    bool factorized_ = false;
    double shift_ = 0.0;
};

ModalResult sparse_path(const FeSystem& sys, int N, bool derivatives, const ModalOptions& options) {
    const Eigen::Index n = sys.stiffness.rows();
    // One extra mode tells whether mode N is separated from the modes left out.
    const int wanted = static_cast<int>(std::min<Eigen::Index>(N + 1, n - 1));
    const int ncv = static_cast<int>(std::min<Eigen::Index>(n, std::max(2 * wanted + 1, wanted + 20)));

    using BOp = Spectra::SparseSymMatProd<double>;
    CholeskyShiftInvert op(sys.stiffness, sys.mass);
    BOp bop(sys.mass);
    // Shift 0 targets the lowest modes; a structure with rigid-body modes has a singular K, then
    // a small negative shift keeps K - sigma M factorizable.
    double sigma = 0.0;
    try {
        op.set_shift(0.0);
    } catch (const std::invalid_argument&) {
        sigma = negative_shift(sys);
    }
    Spectra::SymGEigsShiftSolver<CholeskyShiftInvert, BOp, Spectra::GEigsMode::ShiftInvert> solver(op, bop, wanted, ncv, sigma);
    solver.init();
    solver.compute(Spectra::SortRule::LargestMagn, 1000, 1e-12);
    if (solver.info() != Spectra::CompInfo::Successful)
        throw NumericalError("eigen_solver_failed",
                             fmt::format("the sparse shift-invert eigensolver (Spectra) did not converge for {} modes "
                                         "of a {}-DOF model", wanted, n));
    Vec values = solver.eigenvalues();
    Mat vectors = solver.eigenvectors();  // M-orthonormal
    std::vector<int> order(values.size());
    std::iota(order.begin(), order.end(), 0);
    std::sort(order.begin(), order.end(), [&](int a, int b) { return values(a) < values(b); });
    Vec lambda(values.size());
    Mat phi(n, values.size());
    for (std::size_t i = 0; i < order.size(); ++i) {
        lambda(static_cast<Eigen::Index>(i)) = values(order[i]);
        phi.col(static_cast<Eigen::Index>(i)) = vectors.col(order[i]);
    }
    refuse_zero_frequencies(lambda, N, sigma, n);
    fix_signs(phi, sys.sign_reference);

    ModalResult out;
    out.used_sparse = true;
    const std::vector<int> cluster_of =
        derivatives ? prepare_clusters(phi, lambda, N, sys, options, out) : std::vector<int>(lambda.size(), -1);
    out.omega = lambda.head(N).cwiseMax(0.0).cwiseSqrt();
    out.modes = phi.leftCols(N);
    out.participation = out.modes.transpose() * sys.observation;
    if (!derivatives) return out;

    const std::size_t design_size = sys.d_stiffness.size();
    std::vector<Vec> d_omega(design_size, Vec(N));
    std::vector<Mat> d_participation(design_size, Mat(N, sys.observation.cols()));
    // Nelson's method: (K - l_r M) v = -(dK - l_r dM) phi_r + dl_r M phi_r with the entry of phi_r
    // of largest magnitude held at zero, then dphi_r = v + c phi_r, c = -phi_r' M v - phi_r' dM phi_r / 2.
    // Modes of a degenerate cluster use the bordered system of degenerate_mode_derivative instead.
    // K - l_r M has the same sparsity for every mode (pinning zeroes values, keeps the pattern), so
    // the symbolic analysis of the sparse LU is done once.
    SparseMatrix pattern = sys.stiffness + sys.mass;
    pattern.makeCompressed();
    // K and M on that pattern (explicit zeros kept), so K - l_r M is one vector operation on the values.
    SparseMatrix k_on_pattern = sys.stiffness + 0.0 * sys.mass, m_on_pattern = 0.0 * sys.stiffness + sys.mass;
    k_on_pattern.makeCompressed();
    m_on_pattern.makeCompressed();
    const Eigen::Index pattern_size = k_on_pattern.nonZeros();
    const Eigen::Map<const Vec> k_values(k_on_pattern.valuePtr(), pattern_size), m_values(m_on_pattern.valuePtr(), pattern_size);
    if (m_on_pattern.nonZeros() != pattern_size ||
        !std::equal(k_on_pattern.innerIndexPtr(), k_on_pattern.innerIndexPtr() + pattern_size, m_on_pattern.innerIndexPtr()))
        throw std::logic_error("sparse_path: K and M on the pattern of K + M differ in structure");
    SparseMatrix A = k_on_pattern;
    // Symmetric indefinite LDL' (no pivoting) with one AMD ordering: with the largest entry of
    // phi_r pinned the matrix is nonsingular; a failed or inaccurate factorization is caught by
    // the residual check below and retried with a pivoting sparse LU.
    Eigen::SimplicialLDLT<SparseMatrix> ldlt;
    ldlt.analyzePattern(pattern);
    Eigen::SparseLU<SparseMatrix> lu;
    bool lu_analyzed = false;
    for (int r = 0; r < N; ++r) {
        const Vec phi_r = out.modes.col(r);
        const Vec m_phi = sys.mass * phi_r;
        Mat rhs(n, static_cast<Eigen::Index>(design_size));
        std::vector<double> d_lambda(design_size), phi_dm_phi(design_size);
        for (std::size_t k = 0; k < design_size; ++k) {
            const Vec dk_phi = sys.d_stiffness[k] * phi_r, dm_phi = sys.d_mass[k] * phi_r;
            phi_dm_phi[k] = phi_r.dot(dm_phi);
            d_lambda[k] = phi_r.dot(dk_phi) - lambda(r) * phi_dm_phi[k];
            rhs.col(static_cast<Eigen::Index>(k)) = -(dk_phi - lambda(r) * dm_phi) + d_lambda[k] * m_phi;
        }
        Mat d_phi(n, static_cast<Eigen::Index>(design_size));
        if (cluster_of[static_cast<std::size_t>(r)] >= 0) {
            d_phi = degenerate_mode_derivative(sys, lambda(r), out.modes, cluster_of, r, rhs);
        } else {
            Eigen::Index pinned = 0;
            phi_r.cwiseAbs().maxCoeff(&pinned);
            Eigen::Map<Vec>(A.valuePtr(), pattern_size) = k_values - lambda(r) * m_values;  // K - l_r M
            for (Eigen::Index j = 0; j < A.outerSize(); ++j)
                for (SparseMatrix::InnerIterator it(A, j); it; ++it)
                    if (it.row() == pinned || it.col() == pinned) it.valueRef() = (it.row() == it.col()) ? 1.0 : 0.0;
            rhs.row(pinned).setZero();
            ldlt.factorize(A);
            Mat v;
            if (ldlt.info() == Eigen::Success) v = ldlt.solve(rhs);
            if (ldlt.info() != Eigen::Success || !v.allFinite() ||
                (A * v - rhs).norm() > 1e-10 * (rhs.norm() + A.norm() * v.norm())) {
                if (!lu_analyzed) {
                    lu.analyzePattern(pattern);
                    lu_analyzed = true;
                }
                lu.factorize(A);
                if (lu.info() != Eigen::Success)
                    throw NumericalError("eigen_solver_failed",
                                         fmt::format("Nelson's method: factorization failed for mode {}", r + 1));
                v = lu.solve(rhs);
            }
            for (std::size_t k = 0; k < design_size; ++k) {
                const auto kk = static_cast<Eigen::Index>(k);
                const double c = -m_phi.dot(v.col(kk)) - 0.5 * phi_dm_phi[k];
                d_phi.col(kk) = v.col(kk) + c * phi_r;
            }
        }
        for (std::size_t k = 0; k < design_size; ++k) {
            d_omega[k](r) = d_lambda[k] / (2.0 * out.omega(r));
            d_participation[k].row(r) = d_phi.col(static_cast<Eigen::Index>(k)).transpose() * sys.observation;
            if (!sys.d_observation.empty()) d_participation[k].row(r) += phi_r.transpose() * sys.d_observation[k];
        }
    }
    out.d_omega = std::move(d_omega);
    out.d_participation = std::move(d_participation);
    return out;
}

}  // namespace

ModalResult modal_analysis(const FeSystem& unscaled, int modes, bool derivatives, const ModalOptions& options) {
    const Eigen::Index n = unscaled.stiffness.rows();
    if (modes < 1 || modes > n)
        throw NumericalError("too_few_dofs", fmt::format("{} modes requested but the model has only {} free DOFs", modes, n));
    if (derivatives && (unscaled.d_stiffness.size() != unscaled.d_mass.size()))
        throw std::logic_error("modal_analysis: d_stiffness and d_mass differ in size");
    // Symmetric diagonal scaling D = diag(M)^(-1/2): beam and plate DOFs mix displacements and
    // rotations (entries of K from EI/l^3 down to EI l), which costs the low modes digits. The
    // congruent pencil (DKD, DMD) has the same eigenvalues; phi = D phi_s and c' phi = (D c)' phi_s.
    // D is held fixed at this x, so the sensitivities of the scaled pencil are those of (K, M).
    const Vec d = unscaled.mass.diagonal().cwiseAbs().cwiseMax(1e-300).cwiseSqrt().cwiseInverse();
    FeSystem system;
    system.stiffness = d.asDiagonal() * unscaled.stiffness * d.asDiagonal();
    system.mass = d.asDiagonal() * unscaled.mass * d.asDiagonal();
    if (derivatives) {
        for (std::size_t k = 0; k < unscaled.d_stiffness.size(); ++k) {
            system.d_stiffness.push_back(d.asDiagonal() * unscaled.d_stiffness[k] * d.asDiagonal());
            system.d_mass.push_back(d.asDiagonal() * unscaled.d_mass[k] * d.asDiagonal());
        }
    }
    system.observation = d.asDiagonal() * unscaled.observation;
    if (derivatives)
        for (const Mat& dc : unscaled.d_observation) system.d_observation.push_back(d.asDiagonal() * dc);
    if (unscaled.sign_reference.size() == n) {
        system.sign_reference = d.asDiagonal() * (unscaled.mass * unscaled.sign_reference);
    } else {
        system.sign_reference.resize(n);
        for (Eigen::Index i = 0; i < n; ++i)
            system.sign_reference(i) = std::sin(1.2345 * static_cast<double>(i) + 0.5) + 0.1;
    }

    // A material, geometry or coupling value far out of scale (E = 1e300, e31 = 1e300) overflows
    // K or M; an underflowing one (E = 1e-300) leaves a numerically singular pencil. Name that
    // condition rather than let the eigensolver fail on it with its own words.
    const auto all_finite = [](const SparseMatrix& A) {
        return Eigen::Map<const Vec>(A.valuePtr(), A.nonZeros()).allFinite();
    };
    if (!all_finite(system.stiffness) || !all_finite(system.mass))
        throw NumericalError("non_finite_model",
                             fmt::format("the {}-DOF model's {} matrix has Inf or NaN entries: a material, geometry or "
                                         "coupling value of the config is out of scale (e.g. E, rho, thickness, e31)",
                                         n, all_finite(system.stiffness) ? "mass" : "stiffness"));
    bool sparse = options.path == EigenPath::sparse || (options.path == EigenPath::automatic && n > options.dense_limit);
    if (sparse && modes + 2 >= n) sparse = false;  // Lanczos needs room; such a model is small anyway
    ModalResult result;
    try {
        result = sparse ? sparse_path(system, modes, derivatives, options) : dense_path(system, modes, derivatives, options);
    } catch (const NumericalError&) {
        throw;
    } catch (const std::exception& e) {
        // Spectra and Eigen report a failed factorization or tridiagonal solve as a plain exception.
        throw NumericalError("eigen_solver_failed",
                             fmt::format("the {} eigensolver failed on the {}-DOF model ({}): K or M is too "
                                         "ill-conditioned, usually because a material, geometry or coupling value of "
                                         "the config is out of scale (e.g. E, rho, thickness, e31)",
                                         sparse ? "sparse shift-invert" : "dense", n, e.what()));
    }
    if (!result.omega.allFinite())
        throw NumericalError("non_finite_model",
                             fmt::format("the {}-DOF model has a non-finite natural frequency: a material, geometry "
                                         "or coupling value of the config is out of scale (e.g. E, rho, thickness)",
                                         n));
    result.modes = d.asDiagonal() * result.modes;
    return result;
}

}  // namespace flexloc::fe
