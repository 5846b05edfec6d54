// First modal form (2.47)-(2.50) and diagonal Gramians (4.61)-(4.62), Lemma 4.2.2.
#include "core/modal_form.hpp"
#include "flexloc/errors.hpp"
#include "flexloc/modal.hpp"

#include <fmt/format.h>

#include <cmath>

namespace flexloc {

namespace {

// One first-modal-form build, used for the value (tangent = false) and for each derivative
// direction (tangent = true, with the product rule through omega).
struct ModalPieces {
    const Vec& omega;
    const Vec* d_omega;  // null for the value
    const Vec& zeta;
    const Mat& Lw;   // N x n_d
    const Mat& Lu;   // N x n_u
    const Mat& Cy;   // n_u x N
    const Mat& Ce;   // n_e x N
    const Mat* dLw;
    const Mat* dLu;
    const Mat* dCy;
    const Mat* dCe;
};

// Writes the nonzero pattern of (2.47)-(2.50) into A, B1, B2, C1, C2, which are zero on entry.
void fill(const ModalPieces& p, Eigen::Ref<Mat> A, Eigen::Ref<Mat> B1, Eigen::Ref<Mat> B2, Eigen::Ref<Mat> C1,
          Eigen::Ref<Mat> C2) {
    const int N = static_cast<int>(p.omega.size());
    for (int i = 0; i < N; ++i) {
        const double w = p.omega[i];
        const int r = 2 * i;
        if (!p.d_omega) {
            A(r, r + 1) = w;
            A(r + 1, r) = -w;
            A(r + 1, r + 1) = -2.0 * p.zeta[i] * w;
            // force input b -> [0; b/w]; displacement output c -> [c 0]; rate output c -> [0 c w]
            B1.row(r + 1) = p.Lw.row(i) / w;
            B2.row(r + 1) = p.Lu.row(i) / w;
            C1.col(r) = p.Ce.col(i);
            C2.col(r + 1) = p.Cy.col(i) * w;
        } else {
            const double dw = (*p.d_omega)[i];
            A(r, r + 1) = dw;
            A(r + 1, r) = -dw;
            A(r + 1, r + 1) = -2.0 * p.zeta[i] * dw;
            B1.row(r + 1) = p.dLw->row(i) / w - p.Lw.row(i) * (dw / (w * w));
            B2.row(r + 1) = p.dLu->row(i) / w - p.Lu.row(i) * (dw / (w * w));
            C1.col(r) = p.dCe->col(i);
            C2.col(r + 1) = p.dCy->col(i) * w + p.Cy.col(i) * dw;
        }
    }
}

ModalPieces pieces(const ModalPlant& plant, int direction) {
    ModalPieces p{plant.omega.value, nullptr, plant.zeta,
                  plant.disturbance_input.value, plant.control_input.value,
                  plant.sensor_output.value, plant.error_output.value,
                  nullptr, nullptr, nullptr, nullptr};
    if (direction >= 0) {
        const auto k = static_cast<std::size_t>(direction);
        p.d_omega = &plant.omega.d[k];
        p.dLw = &plant.disturbance_input.d[k];
        p.dLu = &plant.control_input.d[k];
        p.dCy = &plant.sensor_output.d[k];
        p.dCe = &plant.error_output.d[k];
    }
    return p;
}

}  // namespace

namespace detail {

void check_first_modal_form(const ModalPlant& plant) {
    const int N = plant.modes();
    if (plant.zeta.size() != N || plant.disturbance_input.value.rows() != N ||
        plant.control_input.value.rows() != N || plant.sensor_output.value.cols() != N ||
        plant.error_output.value.cols() != N)
        throw Error(fmt::format("modal plant: inconsistent sizes (N = {} modes)", N));
    for (int i = 0; i < N; ++i) {
        if (!(plant.omega.value[i] > 0.0) || !std::isfinite(plant.omega.value[i]))
            throw NumericalError("nonpositive_frequency",
                                 fmt::format("modal plant: omega_{} = {} is not a positive finite frequency "
                                             "(rigid-body modes are not supported: add supports)",
                                             i + 1, plant.omega.value[i]));
    }
}

void write_first_modal_form(const ModalPlant& plant, int direction, Eigen::Ref<Mat> A, Eigen::Ref<Mat> B1,
                            Eigen::Ref<Mat> B2, Eigen::Ref<Mat> C1, Eigen::Ref<Mat> C2) {
    fill(pieces(plant, direction), A, B1, B2, C1, C2);
}

}  // namespace detail

ModalStateSpace first_modal_form(const ModalPlant& plant) {
    detail::check_first_modal_form(plant);
    const int N = plant.modes();
    const long nd = plant.disturbance_input.value.cols(), nu = plant.control_input.value.cols();
    const long ne = plant.error_output.value.rows(), ny = plant.sensor_output.value.rows();
    ModalStateSpace s;
    auto zero = [&](Mat& A, Mat& B1, Mat& B2, Mat& C1, Mat& C2) {
        A.setZero(2 * N, 2 * N);
        B1.setZero(2 * N, nd);
        B2.setZero(2 * N, nu);
        C1.setZero(ne, 2 * N);
        C2.setZero(ny, 2 * N);
    };
    zero(s.A.value, s.B1.value, s.B2.value, s.C1.value, s.C2.value);
    fill(pieces(plant, -1), s.A.value, s.B1.value, s.B2.value, s.C1.value, s.C2.value);
    const int n = plant.design_size();
    for (DMat* m : {&s.A, &s.B1, &s.B2, &s.C1, &s.C2}) m->d.resize(n);
    for (int k = 0; k < n; ++k) {
        zero(s.A.d[k], s.B1.d[k], s.B2.d[k], s.C1.d[k], s.C2.d[k]);
        fill(pieces(plant, k), s.A.d[k], s.B1.d[k], s.B2.d[k], s.C1.d[k], s.C2.d[k]);
    }
    return s;
}

DVec diagonal_gramian(const GeneralizedPlant& plant, const DMat& M, bool controllability) {
    const Mat& A = plant.A.value;
    const int n = plant.states();
    const int nd = static_cast<int>(M.d.size());
    DVec out;
    out.value.setZero(n);
    out.d.assign(nd, Vec::Zero(n));
    // Squared Frobenius norm of the block's rows of B (or columns of C) and its derivative.
    auto block_norm2 = [&](const Mat& X, int offset, int size) {
        return controllability ? X.middleRows(offset, size).squaredNorm() : X.middleCols(offset, size).squaredNorm();
    };
    auto block_dnorm2 = [&](const Mat& X, const Mat& dX, int offset, int size) {
        return controllability ? 2.0 * (X.middleRows(offset, size).cwiseProduct(dX.middleRows(offset, size))).sum()
                               : 2.0 * (X.middleCols(offset, size).cwiseProduct(dX.middleCols(offset, size))).sum();
    };
    for (const ModalBlock& b : plant.blocks) {
        const int o = b.offset;
        const double nrm = block_norm2(M.value, o, b.size);
        if (b.size == 2) {
            // A_i = [0 w; -w -2 zeta w]: A_i + A_i' = diag(0, -4 zeta w), so (4.63): l = ||B_i||^2/(4 zeta w).
            const double w = A(o, o + 1);
            const double two_zeta_w = -A(o + 1, o + 1);  // 2 zeta w
            const double denom = 2.0 * two_zeta_w;       // 4 zeta w
            if (!(denom > 0.0))
                throw NumericalError("undamped_mode",
                                     fmt::format("diagonal Gramian: block at state {} (w = {}) has no damping; "
                                                 "the diagonal Gramian (4.61) needs zeta > 0",
                                                 o + 1, w));
            out.value[o] = out.value[o + 1] = nrm / denom;
            for (int k = 0; k < nd; ++k) {
                const double ddenom = -2.0 * plant.A.d[k](o + 1, o + 1);
                const double dl = block_dnorm2(M.value, M.d[k], o, 2) / denom - nrm * ddenom / (denom * denom);
                out.d[k][o] = out.d[k][o + 1] = dl;
            }
        } else {
            const double a = A(o, o);
            if (!(a < 0.0))
                throw NumericalError("unstable_weight",
                                     fmt::format("diagonal Gramian: real pole {} at state {} is not stable", a, o + 1));
            out.value[o] = -nrm / (2.0 * a);  // (4.67)
            for (int k = 0; k < nd; ++k) {
                const double da = plant.A.d[k](o, o);
                out.d[k][o] = -block_dnorm2(M.value, M.d[k], o, 1) / (2.0 * a) + nrm * da / (2.0 * a * a);
            }
        }
    }
    return out;
}

}  // namespace flexloc
