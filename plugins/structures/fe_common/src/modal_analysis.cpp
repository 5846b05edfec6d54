#include "fe_common/modal_analysis.hpp"

#include "flexloc/errors.hpp"

#include <Eigen/Eigenvalues>
#include <Eigen/SparseCholesky>
#include <Eigen/SparseLU>
#include <Spectra/MatOp/SparseSymMatProd.h>
#include <Spectra/MatOp/SymShiftInvert.h>
#include <Spectra/SymGEigsShiftSolver.h>
#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <numeric>

namespace flexloc::fe {

namespace {

// Fixes the arbitrary sign of each mode: reference' phi > 0 (see FeSystem::sign_reference).
void fix_signs(Mat& phi, const Vec& reference) {
    for (Eigen::Index r = 0; r < phi.cols(); ++r)
        if (reference.dot(phi.col(r)) < 0.0) phi.col(r) *= -1.0;
}

// Nearly repeated eigenvalue pairs among modes 0..count-1 (and between count-1 and the next one,
// when `next` is given): their mode shapes, hence the participations, have no derivative.
void check_distinct(const Vec& lambda, int count, double tolerance) {
    for (int r = 0; r + 1 < std::min<int>(count + 1, static_cast<int>(lambda.size())); ++r) {
        const double scale = std::max(std::abs(lambda(r + 1)), std::abs(lambda(r)));
        if (scale > 0 && std::abs(lambda(r + 1) - lambda(r)) <= tolerance * scale) {
            throw NumericalError(
                "repeated_eigenvalues",
                fmt::format("modes {} and {} have (nearly) the same frequency ({:.9g} and {:.9g} rad/s, relative gap "
                            "{:.2e} <= {:.1e}): their mode shapes are not unique, so the modal participations have no "
                            "derivative at this design{}; move a pair or disturbance off the symmetry line",
                            r + 1, r + 2, std::sqrt(std::max(0.0, lambda(r))), std::sqrt(std::max(0.0, lambda(r + 1))),
                            std::abs(lambda(r + 1) - lambda(r)) / scale, tolerance,
                            r + 1 == count ? " (the pair straddles the last retained mode)" : ""));
        }
    }
}

ModalResult dense_path(const FeSystem& sys, int N, bool derivatives, const ModalOptions& options) {
    const Mat K = Mat(sys.stiffness), M = Mat(sys.mass);
    Eigen::GeneralizedSelfAdjointEigenSolver<Mat> solver(K, M, Eigen::ComputeEigenvectors | Eigen::Ax_lBx);
    if (solver.info() != Eigen::Success)
        throw NumericalError("eigen_solver_failed", "the dense generalized eigensolver failed (is M positive definite?)");
    const Vec lambda = solver.eigenvalues();
    Mat phi_all = solver.eigenvectors();  // M-orthonormal, all n modes
    fix_signs(phi_all, sys.sign_reference);

    ModalResult out;
    out.omega = lambda.head(N).cwiseMax(0.0).cwiseSqrt();
    out.modes = phi_all.leftCols(N);
    out.participation = out.modes.transpose() * sys.observation;
    if (!derivatives) return out;
    check_distinct(lambda, N, options.repeated_tolerance);

    // Full modal expansion (5.4) with the corrected (5.5): dphi_r = sum_j c_jr phi_j over all n modes.
    const Mat Q = phi_all.transpose() * sys.observation;  // n x m
    const Eigen::Index n = lambda.size();
    for (std::size_t k = 0; k < sys.d_stiffness.size(); ++k) {
        const Mat GK = phi_all.transpose() * (sys.d_stiffness[k] * out.modes);  // n x N
        const Mat GM = phi_all.transpose() * (sys.d_mass[k] * out.modes);
        Vec d_omega(N);
        Mat coefficients(n, N);
        for (int r = 0; r < N; ++r) {
            const double d_lambda = GK(r, r) - lambda(r) * GM(r, r);
            d_omega(r) = d_lambda / (2.0 * out.omega(r));
            for (Eigen::Index j = 0; j < n; ++j) {
                coefficients(j, r) = (j == r) ? -0.5 * GM(r, r)
                                              : (GK(j, r) - lambda(r) * GM(j, r)) / (lambda(r) - lambda(j));
            }
        }
        out.d_omega.push_back(d_omega);
        Mat dp = coefficients.transpose() * Q;
        if (!sys.d_observation.empty()) dp += out.modes.transpose() * sys.d_observation[k];
        out.d_participation.push_back(dp);
    }
    return out;
}

ModalResult sparse_path(const FeSystem& sys, int N, bool derivatives, const ModalOptions& options) {
    const Eigen::Index n = sys.stiffness.rows();
    // One extra mode tells whether mode N is separated from the modes left out.
    const int wanted = static_cast<int>(std::min<Eigen::Index>(N + 1, n - 1));
    const int ncv = static_cast<int>(std::min<Eigen::Index>(n, std::max(2 * wanted + 1, wanted + 20)));

    using Op = Spectra::SymShiftInvert<double, Eigen::Sparse, Eigen::Sparse>;
    using BOp = Spectra::SparseSymMatProd<double>;
    Op op(sys.stiffness, sys.mass);
    BOp bop(sys.mass);
    // Shift 0 targets the lowest modes; a structure with rigid-body modes has a singular K, then
    // a small negative shift keeps K - sigma M factorizable.
    double sigma = 0.0;
    try {
        op.set_shift(0.0);
    } catch (const std::invalid_argument&) {
        const double ratio = sys.stiffness.diagonal().cwiseAbs().maxCoeff() / sys.mass.diagonal().cwiseAbs().maxCoeff();
        sigma = -1e-8 * ratio;
    }
    Spectra::SymGEigsShiftSolver<Op, BOp, Spectra::GEigsMode::ShiftInvert> solver(op, bop, wanted, ncv, sigma);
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
    fix_signs(phi, sys.sign_reference);

    ModalResult out;
    out.used_sparse = true;
    out.omega = lambda.head(N).cwiseMax(0.0).cwiseSqrt();
    out.modes = phi.leftCols(N);
    out.participation = out.modes.transpose() * sys.observation;
    if (!derivatives) return out;
    check_distinct(lambda, N, options.repeated_tolerance);

    const std::size_t design_size = sys.d_stiffness.size();
    std::vector<Vec> d_omega(design_size, Vec(N));
    std::vector<Mat> d_participation(design_size, Mat(N, sys.observation.cols()));
    // Nelson's method: (K - l_r M) v = -(dK - l_r dM) phi_r + dl_r M phi_r with the entry of phi_r
    // of largest magnitude held at zero, then dphi_r = v + c phi_r, c = -phi_r' M v - phi_r' dM phi_r / 2.
    // K - l_r M has the same sparsity for every mode (pinning zeroes values, keeps the pattern), so
    // the symbolic analysis of the sparse LU is done once.
    SparseMatrix pattern = sys.stiffness + sys.mass;
    pattern.makeCompressed();
    // Symmetric indefinite LDL' (no pivoting) with one AMD ordering: with the largest entry of
    // phi_r pinned the matrix is nonsingular; a failed or inaccurate factorization is caught by
    // the residual check below and retried with a pivoting sparse LU.
    Eigen::SimplicialLDLT<SparseMatrix> ldlt;
    ldlt.analyzePattern(pattern);
    Eigen::SparseLU<SparseMatrix> lu;
    bool lu_analyzed = false;
    for (int r = 0; r < N; ++r) {
        const Vec phi_r = out.modes.col(r);
        Eigen::Index pinned = 0;
        phi_r.cwiseAbs().maxCoeff(&pinned);
        SparseMatrix A = sys.stiffness - lambda(r) * sys.mass;  // pattern of K + M
        A.makeCompressed();
        for (Eigen::Index j = 0; j < A.outerSize(); ++j)
            for (SparseMatrix::InnerIterator it(A, j); it; ++it)
                if (it.row() == pinned || it.col() == pinned) it.valueRef() = (it.row() == it.col()) ? 1.0 : 0.0;
        ldlt.factorize(A);
        Mat rhs(n, static_cast<Eigen::Index>(design_size));
        std::vector<double> d_lambda(design_size), phi_dm_phi(design_size);
        for (std::size_t k = 0; k < design_size; ++k) {
            const Vec dk_phi = sys.d_stiffness[k] * phi_r, dm_phi = sys.d_mass[k] * phi_r;
            phi_dm_phi[k] = phi_r.dot(dm_phi);
            d_lambda[k] = phi_r.dot(dk_phi) - lambda(r) * phi_dm_phi[k];
            Vec f = -(dk_phi - lambda(r) * dm_phi) + d_lambda[k] * (sys.mass * phi_r);
            f(pinned) = 0.0;
            rhs.col(static_cast<Eigen::Index>(k)) = f;
        }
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
        const Vec m_phi = sys.mass * phi_r;
        for (std::size_t k = 0; k < design_size; ++k) {
            const Vec vk = v.col(static_cast<Eigen::Index>(k));
            const double c = -m_phi.dot(vk) - 0.5 * phi_dm_phi[k];
            const Vec d_phi = vk + c * phi_r;
            d_omega[k](r) = d_lambda[k] / (2.0 * out.omega(r));
            d_participation[k].row(r) = d_phi.transpose() * sys.observation;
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

    bool sparse = options.path == EigenPath::sparse || (options.path == EigenPath::automatic && n > options.dense_limit);
    if (sparse && modes + 2 >= n) sparse = false;  // Lanczos needs room; such a model is small anyway
    ModalResult result =
        sparse ? sparse_path(system, modes, derivatives, options) : dense_path(system, modes, derivatives, options);
    result.modes = d.asDiagonal() * result.modes;
    return result;
}

}  // namespace flexloc::fe
