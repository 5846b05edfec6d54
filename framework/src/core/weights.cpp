// Signal weights in real modal form and the generalized plant (2.51)-(2.60).
#include "core/exactly_zero.hpp"
#include "core/modal_form.hpp"
#include "flexloc/errors.hpp"
#include "flexloc/modal.hpp"
#include "flexloc/weights.hpp"

#include <Eigen/Eigenvalues>
#include <fmt/format.h>

#include <cmath>
#include <complex>
#include <utility>

namespace flexloc {

namespace {

using cd = std::complex<double>;

std::string describe(const TransferFunction& tf) {
    auto poly = [](const std::vector<double>& c) {
        std::string s = "[";
        for (size_t i = 0; i < c.size(); ++i) s += fmt::format("{}{:g}", i ? ", " : "", c[i]);
        return s + "]";
    };
    return fmt::format("num = {}, den = {}", poly(tf.num), poly(tf.den));
}

// Coefficients in descending powers without leading zeros.
std::vector<double> trimmed(const std::vector<double>& c) {
    size_t i = 0;
    while (i + 1 < c.size() && c[i] == 0.0) ++i;
    return {c.begin() + static_cast<long>(i), c.end()};
}

cd polyval(const std::vector<double>& c, cd s) {
    cd v = 0.0;
    for (double ci : c) v = v * s + ci;
    return v;
}

cd polyder_val(const std::vector<double>& c, cd s) {
    cd v = 0.0;
    const int n = static_cast<int>(c.size()) - 1;
    for (int i = 0; i < n; ++i) v = v * s + c[i] * double(n - i);
    return v;
}

}  // namespace

StateSpace realize_modal(const TransferFunction& tf_in) {
    std::vector<double> num = trimmed(tf_in.num), den = trimmed(tf_in.den);
    if (den.empty() || den[0] == 0.0)
        throw NumericalError("weight_invalid", "weight " + describe(tf_in) + ": denominator is zero");
    if (num.size() > den.size())
        throw NumericalError("weight_improper",
                             "weight " + describe(tf_in) + ": improper (numerator degree above denominator degree)");
    const double lead = den[0];
    for (double& c : den) c /= lead;
    for (double& c : num) c /= lead;
    const int order = static_cast<int>(den.size()) - 1;
    // Feedthrough and the strictly proper remainder num - D den.
    double D = 0.0;
    if (static_cast<int>(num.size()) == order + 1) {
        D = num[0];
        std::vector<double> rem(order);
        for (int i = 0; i < order; ++i) rem[i] = num[i + 1] - D * den[i + 1];
        num = rem;
    }
    StateSpace ss;
    ss.D = Mat::Constant(1, 1, D);
    if (order == 0) {
        ss.A.resize(0, 0);
        ss.B.resize(0, 1);
        ss.C.resize(1, 0);
        return ss;
    }
    // Poles: eigenvalues of the companion matrix.
    Mat companion = Mat::Zero(order, order);
    for (int j = 0; j < order; ++j) companion(0, j) = -den[j + 1];
    for (int i = 1; i < order; ++i) companion(i, i - 1) = 1.0;
    Eigen::EigenSolver<Mat> es(companion, false);
    std::vector<cd> poles(es.eigenvalues().data(), es.eigenvalues().data() + order);
    double scale = 1.0;
    for (const cd& p : poles) scale = std::max(scale, std::abs(p));
    for (int i = 0; i < order; ++i) {
        if (poles[i].real() >= 0.0)
            throw NumericalError("weight_unstable",
                                 fmt::format("weight {}: pole {:g}{:+g}j is not stable; weights must be stable "
                                             "(all poles in the open left half plane)",
                                             describe(tf_in), poles[i].real(), poles[i].imag()));
        // A double root of den comes out of the companion matrix split by ~sqrt(eps): 1e-6 catches it.
        for (int j = 0; j < i; ++j)
            if (std::abs(poles[i] - poles[j]) < 1e-6 * scale)
                throw NumericalError("weight_repeated_poles",
                                     fmt::format("weight {}: repeated pole {:g}{:+g}j; the modal realization "
                                                 "needs distinct poles (separate them slightly or factor the weight)",
                                                 describe(tf_in), poles[i].real(), poles[i].imag()));
    }
    ss.A = Mat::Zero(order, order);
    ss.B = Mat::Zero(order, 1);
    ss.C = Mat::Zero(1, order);
    int s = 0;
    std::vector<bool> used(order, false);
    for (int i = 0; i < order; ++i) {
        if (used[i]) continue;
        const cd p = poles[i];
        const cd residue = polyval(num, p) / polyder_val(den, p);
        if (std::abs(p.imag()) <= 1e-9 * scale) {
            // Real pole: r/(s - a) with b = sqrt|r|, c = r/b (equal Gramians for the state).
            const double r = residue.real();
            const double b = std::sqrt(std::abs(r));
            ss.A(s, s) = p.real();
            ss.B(s, 0) = b;
            ss.C(0, s) = b > 0 ? r / b : 0.0;
            used[i] = true;
            s += 1;
        } else {
            int partner = -1;
            for (int j = i + 1; j < order; ++j)
                if (!used[j] && std::abs(poles[j] - std::conj(p)) < 1e-6 * scale) partner = j;
            if (partner < 0) throw NumericalError("weight_invalid", "weight " + describe(tf_in) + ": unpaired complex pole");
            used[i] = used[partner] = true;
            // r/(s-p) + conj: (2 Re r s - 2 Re(r conj p)) / (s^2 + 2 zeta w s + w^2).
            // First modal form with B = [0; b]: C (sI - A)^-1 B = b (c1 w + c2 s) / Delta.
            const double w = std::abs(p);
            const double zeta = -p.real() / w;
            const double c2b = 2.0 * residue.real();
            const double c1b = -2.0 * (residue * std::conj(p)).real() / w;
            const double b = std::sqrt(std::hypot(c1b, c2b));
            ss.A(s, s + 1) = w;
            ss.A(s + 1, s) = -w;
            ss.A(s + 1, s + 1) = -2.0 * zeta * w;
            ss.B(s + 1, 0) = b;
            ss.C(0, s) = b > 0 ? c1b / b : 0.0;
            ss.C(0, s + 1) = b > 0 ? c2b / b : 0.0;
            s += 2;
        }
    }
    return ss;
}

std::vector<ModalBlock> modal_blocks_of(const Mat& A, BlockOrigin origin, int channel, int offset) {
    std::vector<ModalBlock> blocks;
    for (int i = 0; i < A.rows();) {
        const int size = (i + 1 < A.rows() && A(i, i + 1) != 0.0) ? 2 : 1;
        blocks.push_back({offset + i, size, origin, channel});
        i += size;
    }
    return blocks;
}

namespace {

// Block-diagonal combination of SISO weights (one per channel).
struct ChannelWeights {
    StateSpace ss;                      // A (n x n), B (n x m), C (m x n), D (m x m)
    std::vector<ModalBlock> blocks;     // offsets relative to this subsystem
};

ChannelWeights combine(const std::vector<TransferFunction>& tfs, BlockOrigin origin, const char* what) {
    std::vector<StateSpace> parts;
    int n = 0;
    const int m = static_cast<int>(tfs.size());
    for (size_t i = 0; i < tfs.size(); ++i) {
        try {
            parts.push_back(realize_modal(tfs[i]));
        } catch (const NumericalError& e) {
            throw NumericalError(e.condition(), fmt::format("{} weight of channel {}: {}", what, i + 1, e.what()));
        }
        n += static_cast<int>(parts.back().A.rows());
    }
    ChannelWeights cw;
    cw.ss.A = Mat::Zero(n, n);
    cw.ss.B = Mat::Zero(n, m);
    cw.ss.C = Mat::Zero(m, n);
    cw.ss.D = Mat::Zero(m, m);
    int o = 0;
    for (int i = 0; i < m; ++i) {
        const StateSpace& p = parts[i];
        const int k = static_cast<int>(p.A.rows());
        cw.ss.A.block(o, o, k, k) = p.A;
        cw.ss.B.block(o, i, k, 1) = p.B;
        cw.ss.C.block(i, o, 1, k) = p.C;
        cw.ss.D(i, i) = p.D(0, 0);
        auto blocks = modal_blocks_of(p.A, origin, i, o);
        cw.blocks.insert(cw.blocks.end(), blocks.begin(), blocks.end());
        o += k;
    }
    return cw;
}

}  // namespace

TransferFunctionWeighting::TransferFunctionWeighting(SignalWeights weights) : weights_(std::move(weights)) {}

GeneralizedPlant TransferFunctionWeighting::generalized_plant(const ModalPlant& plant) const {
    detail::check_first_modal_form(plant);
    const int nd = static_cast<int>(plant.disturbance_input.value.cols());
    const int nu = static_cast<int>(plant.control_input.value.cols());
    const int ne = static_cast<int>(plant.error_output.value.rows());
    const int ny = static_cast<int>(plant.sensor_output.value.rows());
    auto check = [](size_t got, int want, const char* what) {
        if (static_cast<int>(got) != want)
            throw Error(fmt::format("signal weights: {} {} weights for {} channels", got, what, want));
    };
    check(weights_.disturbance.size(), nd, "disturbance");
    check(weights_.sensor_noise.size(), ny, "sensor-noise");
    check(weights_.error.size(), ne, "error");
    check(weights_.control.size(), nu, "control");
    const ChannelWeights Ww = combine(weights_.disturbance, BlockOrigin::disturbance_weight, "disturbance");
    const ChannelWeights Wz = combine(weights_.error, BlockOrigin::error_weight, "error");
    const ChannelWeights Wu = combine(weights_.control, BlockOrigin::control_weight, "control");
    const ChannelWeights Ws = combine(weights_.sensor_noise, BlockOrigin::noise_weight, "sensor-noise");

    const int np = 2 * plant.modes();
    const int nw = static_cast<int>(Ww.ss.A.rows()), nz = static_cast<int>(Wz.ss.A.rows());
    const int nuu = static_cast<int>(Wu.ss.A.rows()), ns = static_cast<int>(Ws.ss.A.rows());
    const int n = np + nw + nz + nuu + ns;
    const int ow = np, oz = np + nw, ou = oz + nz, os = ou + nuu;
    const int nW = nd + ny;  // w = [d; n]
    const int nZ = nu + ne;  // z = [u_m; e_m]

    // The plant enters linearly, so one assembly serves the value (constants included) and each
    // derivative direction (constants dropped). The first modal form (2.47)-(2.50) of the value or
    // of direction k is written straight into its blocks (A_m, B_m1, B_m2, C_m1 and C_m2 in place,
    // the last negated there): no first_modal_form matrices per direction. D_m = 0 for structures.
    auto assemble = [&](int k, GeneralizedPlant& g) {
        const bool with_constants = k < 0;
        Mat A = Mat::Zero(n, n), B1 = Mat::Zero(n, nW), B2 = Mat::Zero(n, nu), C1 = Mat::Zero(nZ, n),
            C2 = Mat::Zero(ny, n);
        // (2.52) A_m, (2.53) B_m1 (scaled by D_w below), (2.54) B_m2, (2.55) C_m1 (scaled by D_z
        // below), (2.56) y = -(C_m2 x_m + C_s x_s).
        auto Bm1 = B1.block(0, 0, np, nd);
        auto Cm1 = C1.block(nu, 0, ne, np);
        auto Cm2 = C2.block(0, 0, ny, np);
        detail::write_first_modal_form(plant, k, A.block(0, 0, np, np), Bm1, B2.block(0, 0, np, nu), Cm1, Cm2);
        Cm2 = -Cm2;
        // A derivative direction often leaves the disturbance input or the error output alone
        // (pairs moving on a structure with fixed disturbance points): its products are then the
        // zeros already there. The weights' D are diagonal (one SISO weight per channel,
        // combine()), so those products scale rows or columns.
        const bool Bm1_moves = with_constants || !detail::exactly_zero(Bm1);
        const bool Cm1_moves = with_constants || !detail::exactly_zero(Cm1);
        if (Bm1_moves) {
            A.block(0, ow, np, nw).noalias() = Bm1 * Ww.ss.C;
            Bm1 = Bm1 * Ww.ss.D.diagonal().asDiagonal();
        }
        if (Cm1_moves) {
            A.block(oz, 0, nz, np).noalias() = Wz.ss.B * Cm1;
            Cm1 = Wz.ss.D.diagonal().asDiagonal() * Cm1;
        }
        if (with_constants) {
            A.block(ow, ow, nw, nw) = Ww.ss.A;
            A.block(oz, oz, nz, nz) = Wz.ss.A;
            A.block(ou, ou, nuu, nuu) = Wu.ss.A;
            A.block(os, os, ns, ns) = Ws.ss.A;
            B1.block(ow, 0, nw, nd) = Ww.ss.B;
            B1.block(os, nd, ns, ny) = Ws.ss.B;
            B2.block(ou, 0, nuu, nu) = Wu.ss.B;
            C1.block(0, ou, nu, nuu) = Wu.ss.C;
            C1.block(nu, oz, ne, nz) = Wz.ss.C;
            C2.block(0, os, ny, ns) = -Ws.ss.C;
        }
        DMat* const targets[] = {&g.A, &g.B1, &g.B2, &g.C1, &g.C2};
        Mat* const parts[] = {&A, &B1, &B2, &C1, &C2};
        for (int i = 0; i < 5; ++i) (k < 0 ? targets[i]->value : targets[i]->d[k]) = std::move(*parts[i]);
    };

    GeneralizedPlant g;
    const int ndes = plant.design_size();
    for (DMat* x : {&g.A, &g.B1, &g.B2, &g.C1, &g.C2, &g.D11, &g.D12, &g.D21, &g.D22}) x->d.resize(ndes);
    assemble(-1, g);
    for (int k = 0; k < ndes; ++k) assemble(k, g);
    // (2.57)-(2.60) with D_m = 0
    g.D11.value = Mat::Zero(nZ, nW);
    g.D12.value = Mat::Zero(nZ, nu);
    g.D12.value.topRows(nu) = Wu.ss.D;
    g.D21.value = Mat::Zero(ny, nW);
    g.D21.value.rightCols(ny) = -Ws.ss.D;
    g.D22.value = Mat::Zero(ny, nu);
    for (int k = 0; k < ndes; ++k) {
        g.D11.d[k] = Mat::Zero(nZ, nW);
        g.D12.d[k] = Mat::Zero(nZ, nu);
        g.D21.d[k] = Mat::Zero(ny, nW);
        g.D22.d[k] = Mat::Zero(ny, nu);
    }

    for (int i = 0; i < plant.modes(); ++i) g.blocks.push_back({2 * i, 2, BlockOrigin::physical, i});
    for (const auto* cw : {&Ww, &Wz, &Wu, &Ws}) {
        const int base = cw == &Ww ? ow : cw == &Wz ? oz : cw == &Wu ? ou : os;
        for (ModalBlock b : cw->blocks) {
            b.offset += base;
            g.blocks.push_back(b);
        }
    }
    g.block_diagonal = (nw == 0 && nz == 0);  // no couplings without dynamic W_dist / W_er
    g.physical_states = np;
    for (int i = 0; i < nd; ++i)
        g.w_labels.push_back(i < static_cast<int>(plant.disturbance_labels.size()) ? plant.disturbance_labels[i]
                                                                                  : fmt::format("d{}", i + 1));
    for (int i = 0; i < ny; ++i) g.w_labels.push_back(fmt::format("n{}", i + 1));
    for (int i = 0; i < nu; ++i) {
        const std::string pair =
            i < static_cast<int>(plant.pair_labels.size()) ? plant.pair_labels[i] : fmt::format("pair{}", i + 1);
        g.z_labels.push_back("u(" + pair + ")");
        g.u_labels.push_back("u(" + pair + ")");
        g.y_labels.push_back("y(" + pair + ")");
    }
    for (int i = 0; i < ne; ++i)
        g.z_labels.push_back(i < static_cast<int>(plant.error_labels.size()) ? plant.error_labels[i]
                                                                             : fmt::format("e{}", i + 1));
    return g;
}

}  // namespace flexloc
