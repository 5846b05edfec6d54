// Timings of the control numerics on the size of one optimizer evaluation: a 42-state closed
// loop (10 lightly damped beam modes + 1 disturbance-weight state, and an observer-based
// controller of the same order), as in the thesis' Sec. 6.1 runs.
#include "core/schur_solvers.hpp"
#include "core/small_real_schur.hpp"
#include "engine/process.hpp"
#include "flexloc/control.hpp"
#include "flexloc/double_double.hpp"

#include <benchmark/benchmark.h>

#include <Eigen/Eigenvalues>

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <map>
#include <random>
#include <vector>

namespace {

using flexloc::Mat;
namespace engine = flexloc::engine;
namespace control = flexloc::control;

struct ClosedLoopProblem {
    Mat A_plant, B2, C2;  // 21-state generalized plant (for the CARE timings)
    Mat G_control, Q_control;
    Mat A, B, C;          // 42-state closed loop
    std::vector<Mat> dA, dB, dC;  // 2 design variables
};

ClosedLoopProblem make_problem() {
    constexpr int modes = 10, plant_states = 2 * modes + 1;
    constexpr double zeta = 0.001, pi = 3.14159265358979323846;
    const double actuator = 0.31, disturbance = 0.77;  // positions on a unit simply supported beam
    ClosedLoopProblem p;
    // First modal form (DESIGN.md Sec. 2): A_i = [0 w; -w -2 zeta w], force input [0; b/w],
    // collocated rate sensor [0, b w]; disturbance d = W(s) w0 with W = 10 / (0.03 s + 1).
    Mat A = Mat::Zero(plant_states, plant_states), B1 = Mat::Zero(plant_states, 1), B2 = Mat::Zero(plant_states, 1);
    Mat C1 = Mat::Zero(modes, plant_states), C2 = Mat::Zero(1, plant_states);
    const double weight_pole = -1.0 / 0.03, weight_b = std::sqrt(5.023035733 * 2 / 0.03),
                 weight_c = (10.0 / 0.03) / weight_b;
    const int w_state = 2 * modes;
    A(w_state, w_state) = weight_pole;
    B1(w_state, 0) = weight_b;
    for (int i = 0; i < modes; ++i) {
        const double w = std::pow((i + 1) * pi, 2.0), b_u = std::sin((i + 1) * pi * actuator),
                     b_d = std::sin((i + 1) * pi * disturbance);
        A.block(2 * i, 2 * i, 2, 2) << 0.0, w, -w, -2.0 * zeta * w;
        A(2 * i + 1, w_state) = b_d / w * weight_c;  // the weighted disturbance force
        B2(2 * i + 1, 0) = b_u / w;
        C2(0, 2 * i + 1) = b_u * w;
        C1(i, 2 * i) = 1.0;  // modal displacements
    }
    const double noise = 0.01, control_weight = 1e-4;
    // Observer-based controller from two exact CAREs (the "exact" variant a plugin would run).
    p.A_plant = A;
    p.B2 = B2;
    p.C2 = C2;
    p.G_control = B2 * B2.transpose() / control_weight;
    p.Q_control = C1.transpose() * C1;
    const Mat X = control::care(A, p.G_control, p.Q_control);
    const Mat Y = control::care(A.transpose(), C2.transpose() * C2 / (noise * noise), B1 * B1.transpose());
    const Mat K = B2.transpose() * X / control_weight, L = Y * C2.transpose() / (noise * noise);
    p.A = Mat::Zero(2 * plant_states, 2 * plant_states);
    p.A.topLeftCorner(plant_states, plant_states) = A;
    p.A.topRightCorner(plant_states, plant_states) = -B2 * K;
    p.A.bottomLeftCorner(plant_states, plant_states) = L * C2;
    p.A.bottomRightCorner(plant_states, plant_states) = A - B2 * K - L * C2;
    p.B = Mat::Zero(2 * plant_states, 2);
    p.B.topRows(plant_states).col(0) = B1.col(0);  // weighted disturbance
    p.B.bottomRows(plant_states).col(1) = L * noise;  // sensor noise through the observer gain
    p.C = Mat::Zero(modes + 1, 2 * plant_states);
    p.C.topLeftCorner(modes, plant_states) = C1;
    p.C.bottomRightCorner(1, plant_states) = -K;
    std::mt19937 rng(1);
    std::normal_distribution<double> normal;
    const auto random = [&](Eigen::Index r, Eigen::Index c) {
        Mat M(r, c);
        for (Eigen::Index k = 0; k < M.size(); ++k) M.data()[k] = normal(rng);
        return M;
    };
    for (int k = 0; k < 2; ++k) {
        p.dA.push_back(random(p.A.rows(), p.A.cols()));
        p.dB.push_back(random(p.B.rows(), p.B.cols()));
        p.dC.push_back(random(p.C.rows(), p.C.cols()));
    }
    return p;
}

const ClosedLoopProblem& problem() {
    static const ClosedLoopProblem p = [] {
        engine::tune_process();  // as the CLI: without it glibc's heap trimming dominated h2_squared
        return make_problem();
    }();
    return p;
}

void BM_Lyapunov42(benchmark::State& state) {
    const auto& p = problem();
    const Mat Q = p.B * p.B.transpose();
    for (auto _ : state) benchmark::DoNotOptimize(control::lyapunov(p.A, Q));
    // What the system is: its least damped closed-loop pole.
    const Eigen::VectorXcd poles = Eigen::EigenSolver<Mat>(p.A, false).eigenvalues();
    double min_damping = 1.0;
    for (const auto& pole : poles) min_damping = std::min(min_damping, -pole.real() / std::abs(pole));
    state.counters["max_re_lambda"] = poles.real().maxCoeff();
    state.counters["min_damping_ratio"] = min_damping;
}
BENCHMARK(BM_Lyapunov42)->Unit(benchmark::kMicrosecond);

// For comparison: the two Gramians by two independent SB03MD solves (two Schur forms).
void BM_TwoLyapunov42(benchmark::State& state) {
    const auto& p = problem();
    const Mat Qc = p.B * p.B.transpose(), Qo = p.C.transpose() * p.C;
    const Mat At = p.A.transpose();
    for (auto _ : state) {
        benchmark::DoNotOptimize(control::lyapunov(p.A, Qc));
        benchmark::DoNotOptimize(control::lyapunov(At, Qo));
    }
}
BENCHMARK(BM_TwoLyapunov42)->Unit(benchmark::kMicrosecond);

// A factorization reused across right-hand sides (e.g. one per design variable, (5.28)-(5.29)).
void BM_LyapunovSolverFactor42(benchmark::State& state) {
    const auto& p = problem();
    for (auto _ : state) benchmark::DoNotOptimize(control::LyapunovSolver(p.A));
}
BENCHMARK(BM_LyapunovSolverFactor42)->Unit(benchmark::kMicrosecond);

void BM_LyapunovSolverSolve42(benchmark::State& state) {
    const auto& p = problem();
    const control::LyapunovSolver solver(p.A);
    const Mat Q = p.B * p.B.transpose();
    for (auto _ : state) benchmark::DoNotOptimize(solver.solve(Q));
}
BENCHMARK(BM_LyapunovSolverSolve42)->Unit(benchmark::kMicrosecond);

// ---- The Gramian solves on a Schur form, hand-written against LAPACK (branch trsyl3) ----------
// The Schur form of n lightly damped modes (zeta = 0.005, w_i = (i pi)^2, one real state when n is
// odd) minus a rank-2 collocated feedback 5 G G', G Gaussian: the structure of the closed loops.
// Equations S X + X S' = C (Lyapunov, C = R R') and P X + X Q' = C (Sylvester, two such forms,
// C = R), as h2_squared and BlockTriangularH2 solve them.
struct ModalSchurProblem {
    control::detail::SchurFactor p, q;
    Mat lyapunov_rhs, sylvester_rhs;
};

Mat gaussian_matrix(std::mt19937& rng, Eigen::Index rows, Eigen::Index cols) {
    std::normal_distribution<double> normal;
    Mat M(rows, cols);
    for (Eigen::Index k = 0; k < M.size(); ++k) M.data()[k] = normal(rng);
    return M;
}

Mat modal_closed_loop(std::mt19937& rng, Eigen::Index n) {
    constexpr double zeta = 0.005, pi = 3.14159265358979323846;
    Mat A = Mat::Zero(n, n);
    for (Eigen::Index i = 0; 2 * i + 1 < n; ++i) {
        const double w = std::pow(static_cast<double>(i + 1) * pi, 2.0);
        A.block(2 * i, 2 * i, 2, 2) << 0.0, w, -w, -2.0 * zeta * w;
    }
    if (n % 2 == 1) A(n - 1, n - 1) = -1.0 / 0.03;
    const Mat G = gaussian_matrix(rng, n, 2);
    return A - 5.0 * G * G.transpose();
}

const ModalSchurProblem& modal_schur_problem(Eigen::Index n) {
    thread_local std::map<Eigen::Index, ModalSchurProblem> problems;
    auto [it, inserted] = problems.try_emplace(n);
    if (!inserted) return it->second;
    engine::tune_process();
    std::mt19937 rng(static_cast<unsigned>(n));
    ModalSchurProblem& s = it->second;
    s.p.factor(modal_closed_loop(rng, n), "bench");
    s.q.factor(modal_closed_loop(rng, n), "bench");
    const Mat R = gaussian_matrix(rng, n, n);
    s.lyapunov_rhs = R * R.transpose();
    s.sylvester_rhs = R;
    return s;
}

// LAPACK's unblocked Bartels-Stewart (per-element DLASY2/DLALN2), for comparison.
extern "C" void dtrsyl_(const char* trana, const char* tranb, const int* isgn, const int* m, const int* n,
                        const double* a, const int* lda, const double* b, const int* ldb, double* c, const int* ldc,
                        double* scale, int* info, std::size_t trana_len, std::size_t tranb_len);
void dtrsyl(const Mat& P, const Mat& Q, Mat& X) {
    const int m = static_cast<int>(P.rows()), n = static_cast<int>(Q.rows()), isgn = 1;
    int info = 0;
    double scale = 1.0;
    dtrsyl_("N", "T", &isgn, &m, &n, P.data(), &m, Q.data(), &n, X.data(), &m, &scale, &info, 1, 1);
}

// Times solve(X) on a fresh copy of the right-hand side per iteration.
template <class Solve>
void time_solve(benchmark::State& state, const Mat& rhs, Solve&& solve) {
    Mat X;
    for (auto _ : state) {
        X = rhs;
        solve(X);
        benchmark::DoNotOptimize(X.data());
    }
}
namespace detail = control::detail;
void BM_QuasiTriangularLyapunov(benchmark::State& state) {
    const auto& s = modal_schur_problem(state.range(0));
    Mat row;
    time_solve(state, s.lyapunov_rhs,
               [&](Mat& X) { detail::solve_quasi_triangular_lyapunov(s.p.schur, s.p.blocks, X, row); });
}
void BM_QuasiTriangularLyapunovDtrsyl3(benchmark::State& state) {
    const auto& s = modal_schur_problem(state.range(0));
    Mat backup;
    time_solve(state, s.lyapunov_rhs,
               [&](Mat& X) { detail::lapack_quasi_triangular_sylvester(s.p.schur, s.p.schur, false, X, backup); });
}
void BM_QuasiTriangularLyapunovDtrsyl(benchmark::State& state) {
    const auto& s = modal_schur_problem(state.range(0));
    time_solve(state, s.lyapunov_rhs, [&](Mat& X) { dtrsyl(s.p.schur, s.p.schur, X); });
}
void BM_QuasiTriangularSylvester(benchmark::State& state) {
    const auto& s = modal_schur_problem(state.range(0));
    Mat row;
    time_solve(state, s.sylvester_rhs, [&](Mat& X) {
        detail::solve_quasi_triangular_sylvester(s.p.schur, s.p.blocks, s.q.schur, s.q.blocks, X, row);
    });
}
void BM_QuasiTriangularSylvesterDtrsyl3(benchmark::State& state) {
    const auto& s = modal_schur_problem(state.range(0));
    Mat backup;
    time_solve(state, s.sylvester_rhs,
               [&](Mat& X) { detail::lapack_quasi_triangular_sylvester(s.p.schur, s.q.schur, false, X, backup); });
}
void BM_QuasiTriangularSylvesterDtrsyl(benchmark::State& state) {
    const auto& s = modal_schur_problem(state.range(0));
    time_solve(state, s.sylvester_rhs, [&](Mat& X) { dtrsyl(s.p.schur, s.q.schur, X); });
}
// What BlockTriangularH2 runs (SchurFactor::lapack_sylvester_from decides), transposed as well.
void BM_SolveSylvester(benchmark::State& state) {
    const auto& s = modal_schur_problem(state.range(0));
    const bool transposed = state.range(1) != 0;
    Mat row, scratch;
    time_solve(state, s.sylvester_rhs,
               [&](Mat& X) { detail::solve_sylvester(s.p, s.q, X, transposed, row, scratch); });
}
void schur_sizes(benchmark::internal::Benchmark* b) {
    for (const int n : {21, 42, 75, 101, 126, 150, 201, 402}) b->Arg(n);
    b->Unit(benchmark::kMicrosecond);
}
BENCHMARK(BM_QuasiTriangularLyapunov)->Apply(schur_sizes);
BENCHMARK(BM_QuasiTriangularLyapunovDtrsyl3)->Apply(schur_sizes);
BENCHMARK(BM_QuasiTriangularLyapunovDtrsyl)->Apply(schur_sizes);
BENCHMARK(BM_QuasiTriangularSylvester)->Apply(schur_sizes);
BENCHMARK(BM_QuasiTriangularSylvesterDtrsyl3)->Apply(schur_sizes);
BENCHMARK(BM_QuasiTriangularSylvesterDtrsyl)->Apply(schur_sizes);
BENCHMARK(BM_SolveSylvester)->ArgsProduct({{42, 149, 150, 201}, {0, 1}})->Unit(benchmark::kMicrosecond);

// ---- The Schur form itself (branch `qr`) ----------------------------------------------------
// SchurFactor::factor on the modal closed loop of n states (the hand-written small_real_schur
// below SchurFactor::lapack_schur_from, DGEES from there), against the hand-written form and
// Eigen's RealSchur (the form before branch `qr`) at every size: where lapack_schur_from belongs.
Mat modal_closed_loop_of(Eigen::Index n) {
    engine::tune_process();
    std::mt19937 rng(static_cast<unsigned>(n));
    return modal_closed_loop(rng, n);
}
void BM_SchurFactor(benchmark::State& state) {
    const Mat A = modal_closed_loop_of(state.range(0));
    control::detail::SchurFactor f;
    for (auto _ : state) {
        f.factor(A, "bench");
        benchmark::DoNotOptimize(f.schur.data());
    }
}
void BM_SmallRealSchur(benchmark::State& state) {
    const Mat A = modal_closed_loop_of(state.range(0));
    Mat S, U;
    control::detail::SmallSchurWork work;
    for (auto _ : state) {
        S = A;
        benchmark::DoNotOptimize(control::detail::small_real_schur(S, U, work));
    }
}
void BM_EigenRealSchur(benchmark::State& state) {
    const Mat A = modal_closed_loop_of(state.range(0));
    Eigen::RealSchur<Mat> schur(A.rows());
    for (auto _ : state) {
        schur.compute(A, /*computeU=*/true);
        benchmark::DoNotOptimize(schur.matrixT().data());
    }
}
void schur_form_sizes(benchmark::internal::Benchmark* b) {
    for (const int n : {21, 40, 74, 75, 100, 150, 200}) b->Arg(n);
    b->Unit(benchmark::kMicrosecond);
}
BENCHMARK(BM_SchurFactor)->Apply(schur_form_sizes);
BENCHMARK(BM_SmallRealSchur)->Apply(schur_form_sizes);
BENCHMARK(BM_EigenRealSchur)->Apply(schur_form_sizes);

// Reference point for the Schur step: Eigen's real Schur form with vectors (not used by flexloc).
void BM_EigenRealSchurReference42(benchmark::State& state) {
    const auto& p = problem();
    for (auto _ : state) benchmark::DoNotOptimize(Eigen::RealSchur<Mat>(p.A, true).matrixT()(0, 0));
}
BENCHMARK(BM_EigenRealSchurReference42)->Unit(benchmark::kMicrosecond);

void BM_SpectralAbscissa42(benchmark::State& state) {
    const auto& p = problem();
    for (auto _ : state) benchmark::DoNotOptimize(control::spectral_abscissa(p.A));
}
BENCHMARK(BM_SpectralAbscissa42)->Unit(benchmark::kMicrosecond);

void BM_H2Squared42_NoGradient(benchmark::State& state) {
    const auto& p = problem();
    for (auto _ : state) benchmark::DoNotOptimize(control::h2_squared(p.A, p.B, p.C, {}, {}, {}));
}
BENCHMARK(BM_H2Squared42_NoGradient)->Unit(benchmark::kMicrosecond);

void BM_H2Squared42_TwoDesignVariables(benchmark::State& state) {
    const auto& p = problem();
    for (auto _ : state) benchmark::DoNotOptimize(control::h2_squared(p.A, p.B, p.C, p.dA, p.dB, p.dC));
}
BENCHMARK(BM_H2Squared42_TwoDesignVariables)->Unit(benchmark::kMicrosecond);

// The residual product of the Gramian refinement, A L for the 42-state loop: double-double
// (Dot2, flexloc/double_double.hpp) against the long-double product it replaced.
void BM_DoubleDoubleProduct42(benchmark::State& state) {
    const auto& p = problem();
    const Mat L = control::lyapunov(p.A, p.B * p.B.transpose());
    flexloc::control::DoubleDoubleMat product;
    for (auto _ : state) {
        flexloc::control::double_double_product(p.A, {L, {}}, product);
        benchmark::DoNotOptimize(product.hi.data());
    }
}
BENCHMARK(BM_DoubleDoubleProduct42)->Unit(benchmark::kMicrosecond);

void BM_LongDoubleProduct42(benchmark::State& state) {
    using LongMat = Eigen::Matrix<long double, Eigen::Dynamic, Eigen::Dynamic>;
    const auto& p = problem();
    const LongMat A = p.A.cast<long double>(), L = control::lyapunov(p.A, p.B * p.B.transpose()).cast<long double>();
    LongMat product(A.rows(), A.cols());
    for (auto _ : state) {
        product.noalias() = A * L;
        benchmark::DoNotOptimize(product.data());
    }
}
BENCHMARK(BM_LongDoubleProduct42)->Unit(benchmark::kMicrosecond);

void BM_CareSchur21(benchmark::State& state) {
    const auto& p = problem();
    for (auto _ : state) benchmark::DoNotOptimize(control::care(p.A_plant, p.G_control, p.Q_control));
}
BENCHMARK(BM_CareSchur21)->Unit(benchmark::kMicrosecond);

void BM_CarePencil21(benchmark::State& state) {
    const auto& p = problem();
    const Mat R = Mat::Constant(1, 1, 1e-4);
    for (auto _ : state) benchmark::DoNotOptimize(control::care(p.A_plant, p.B2, p.Q_control, R, Mat()));
}
BENCHMARK(BM_CarePencil21)->Unit(benchmark::kMicrosecond);

void BM_HinfNorm42(benchmark::State& state) {
    const auto& p = problem();
    for (auto _ : state) benchmark::DoNotOptimize(control::hinf_norm(p.A, p.B, p.C, Mat()));
}
BENCHMARK(BM_HinfNorm42)->Unit(benchmark::kMicrosecond);

}  // namespace

BENCHMARK_MAIN();
