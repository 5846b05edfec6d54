// Block diagonalization of the generalized plant, Thm 2.6.1, by Sylvester equations (DESIGN.md §2).
#include "core/exactly_zero.hpp"
#include "flexloc/errors.hpp"
#include "flexloc/modal.hpp"

#include <Eigen/LU>
#include <Eigen/SVD>
#include <fmt/format.h>

#include <algorithm>
#include <utility>
#include <vector>

namespace flexloc {

namespace {

const char* origin_name(BlockOrigin o) {
    switch (o) {
        case BlockOrigin::physical: return "structural mode";
        case BlockOrigin::disturbance_weight: return "disturbance weight";
        case BlockOrigin::error_weight: return "error weight";
        case BlockOrigin::control_weight: return "control weight";
        case BlockOrigin::noise_weight: return "sensor-noise weight";
    }
    return "block";
}

std::string block_name(const ModalBlock& b) { return fmt::format("{} {}", origin_name(b.origin), b.channel + 1); }

// Solver of A_i X - X A_j = R for small blocks (sizes 1 or 2), factored once and reused for
// the value and every derivative direction.
class SmallSylvester {
public:
    SmallSylvester(const Mat& Ai, const Mat& Aj) : si_(static_cast<int>(Ai.rows())), sj_(static_cast<int>(Aj.rows())) {
        const int m = si_ * sj_;
        Mat K = Mat::Zero(m, m);
        // vec(A_i X - X A_j) = (I (x) A_i - A_j' (x) I) vec(X), column-major vec
        for (int c = 0; c < sj_; ++c)
            for (int r = 0; r < si_; ++r) {
                const int row = c * si_ + r;
                for (int rr = 0; rr < si_; ++rr) K(row, c * si_ + rr) += Ai(r, rr);
                for (int cc = 0; cc < sj_; ++cc) K(row, cc * si_ + r) -= Aj(cc, c);
            }
        const Eigen::JacobiSVD<Mat> svd(K);
        const Vec sv = svd.singularValues();
        scale_ = std::max({1.0, Ai.cwiseAbs().maxCoeff(), Aj.cwiseAbs().maxCoeff()});
        separation_ = sv[sv.size() - 1];
        lu_.compute(K);
    }
    // Eigenvalue separation of the two blocks, relative to their size.
    double relative_separation() const { return separation_ / scale_; }
    Mat solve(const Mat& R) const {
        Eigen::Map<const Vec> r(R.data(), R.size());
        Vec x = lu_.solve(r);
        return Eigen::Map<Mat>(x.data(), si_, sj_);
    }

private:
    int si_, sj_;
    double scale_ = 1.0, separation_ = 0.0;
    Eigen::PartialPivLU<Mat> lu_;
};

}  // namespace

GeneralizedPlant block_diagonalize(const GeneralizedPlant& plant) { return block_diagonalize(GeneralizedPlant(plant)); }

// In place: T and dT are computed from g's A before anything of g is overwritten; then B, C and
// their derivatives are transformed where they are, and A keeps its diagonal blocks.
GeneralizedPlant block_diagonalize(GeneralizedPlant&& g) {
    const int K = static_cast<int>(g.blocks.size());
    const int n = g.states();
    const int nd = g.design_size();
    const Mat& G = g.A.value;
    {
        int covered = 0;
        for (const ModalBlock& b : g.blocks) covered += b.size;
        if (covered != n) throw Error(fmt::format("block_diagonalize: blocks cover {} of {} states", covered, n));
    }
    auto blk = [&](const Mat& M, int i, int j) {
        return M.block(g.blocks[i].offset, g.blocks[j].offset, g.blocks[i].size, g.blocks[j].size);
    };
    auto wblk = [&](Mat& M, int i, int j) {
        return M.block(g.blocks[i].offset, g.blocks[j].offset, g.blocks[i].size, g.blocks[j].size);
    };
    // Which derivatives of A are nonzero: where dA_g = 0 (point pairs on a structure whose modes
    // do not depend on x, e.g. beam_modal) every dT_ij below is exactly zero, so neither its
    // Sylvester solves nor its products are formed, and d(T B) = T dB, d(C T^-1) = dC T^-1.
    std::vector<char> A_moves(nd, 0);
    for (int k = 0; k < nd; ++k) A_moves[k] = !detail::exactly_zero(g.A.d[k]);
    // Coupling pattern, including couplings that vanish at this x but not their derivatives.
    std::vector<std::vector<char>> coupled(K, std::vector<char>(K, 0));
    for (int i = 0; i < K; ++i)
        for (int j = 0; j < K; ++j) {
            if (i == j) continue;
            bool nz = (blk(G, i, j).array() != 0.0).any();
            for (int k = 0; k < nd && !nz; ++k) nz = A_moves[k] && (blk(g.A.d[k], i, j).array() != 0.0).any();
            coupled[i][j] = nz;
        }
    // Topological order: block i after every block j it depends on (A_g(i, j) != 0).
    std::vector<int> order, indegree(K, 0);
    for (int i = 0; i < K; ++i)
        for (int j = 0; j < K; ++j) indegree[i] += coupled[i][j];
    std::vector<char> placed(K, 0);
    for (int round = 0; round < K; ++round) {
        int next = -1;
        for (int i = 0; i < K && next < 0; ++i)
            if (!placed[i] && indegree[i] == 0) next = i;
        if (next < 0)
            throw NumericalError("not_block_triangular",
                                 "block_diagonalize: the generalized plant's state matrix is not block triangular "
                                 "(a feedback loop between subsystems); Thm 2.6.1 does not apply");
        placed[next] = 1;
        order.push_back(next);
        for (int i = 0; i < K; ++i)
            if (coupled[i][next]) --indegree[i];
    }
    std::vector<int> position(K);
    for (int p = 0; p < K; ++p) position[order[p]] = p;

    Mat T = Mat::Identity(n, n);
    std::vector<Mat> dT(nd);  // zero (and not stored) where A does not move
    for (int d = 0; d < nd; ++d)
        if (A_moves[d]) dT[d].setZero(n, n);
    std::vector<std::vector<char>> nonzero(K, std::vector<char>(K, 0));  // T_ij present
    for (int pi = 0; pi < K; ++pi) {
        const int i = order[pi];
        for (int pj = pi - 1; pj >= 0; --pj) {
            const int j = order[pj];
            // Right-hand side G_ij + sum_{j<k<i} T_ik G_kj (positions in topological order).
            bool any = coupled[i][j];
            for (int pk = pj + 1; pk < pi && !any; ++pk) any = nonzero[i][order[pk]] && coupled[order[pk]][j];
            if (!any) continue;
            const Mat Aii = blk(G, i, i), Ajj = blk(G, j, j);
            const SmallSylvester syl(Aii, Ajj);
            if (syl.relative_separation() < 1e-9)
                throw NumericalError(
                    "repeated_eigenvalues",
                    fmt::format("block_diagonalize: {} and {} have (nearly) the same eigenvalues (relative "
                                "separation {:.2e}); Thm 2.6.1 needs distinct eigenvalues: change the weight's poles",
                                block_name(g.blocks[i]), block_name(g.blocks[j]), syl.relative_separation()));
            Mat R = blk(G, i, j);
            for (int pk = pj + 1; pk < pi; ++pk) {
                const int k = order[pk];
                if (nonzero[i][k] && coupled[k][j]) R += blk(T, i, k) * blk(G, k, j);
            }
            const Mat Tij = syl.solve(R);
            wblk(T, i, j) = Tij;
            nonzero[i][j] = 1;
            for (int d = 0; d < nd; ++d) {
                if (!A_moves[d]) continue;
                const Mat& dG = g.A.d[d];
                Mat dR = blk(dG, i, j) - blk(dG, i, i) * Tij + Tij * blk(dG, j, j);
                for (int pk = pj + 1; pk < pi; ++pk) {
                    const int k = order[pk];
                    if (nonzero[i][k] && coupled[k][j])
                        dR += blk(dT[d], i, k) * blk(G, k, j) + blk(T, i, k) * blk(dG, k, j);
                }
                wblk(dT[d], i, j) = syl.solve(dR);
            }
        }
    }
    // T = I + N with N's blocks N_ij = T_ij (i placed after j in the topological order) in a few
    // block columns j (the weight states the modes depend on): products with N and dT (same
    // pattern) go by those block columns, O(n m) each instead of O(n^2 m), and C T^-1 is a block
    // back substitution X_j = C_j - X N(:, j) for j from the last block, so
    // d(C T^-1) = (dC - (C T^-1) dT) T^-1 needs neither T^-1 nor the n^3 T^-1 dT T^-1.
    const Mat N = T - Mat::Identity(n, n);
    std::vector<int> columns;  // blocks j with some T_ij != 0, in reverse topological order
    for (int pj = K - 1; pj >= 0; --pj) {
        bool any = false;
        for (int i = 0; i < K && !any; ++i) any = nonzero[i][order[pj]];
        if (any) columns.push_back(order[pj]);
    }
    auto cols = [&](auto& M, int b) { return M.middleCols(g.blocks[b].offset, g.blocks[b].size); };
    auto rows = [&](auto& M, int b) { return M.middleRows(g.blocks[b].offset, g.blocks[b].size); };
    // out += Nm M for Nm = N or a dT. M may be `out` itself (B <- T B in place): N's block
    // columns j come from the last in the topological order, and N_ij != 0 only for blocks i
    // placed after j, so rows(M, j) is still unchanged when it is read (copied first, as the
    // product writes all of out).
    // The inner dimension of these products is a block size (1 or 2): coefficient-wise
    // (lazyProduct) they cost what they multiply, where a general matrix product packs its
    // operands first (~4k instructions per call, 128 calls per beam_modal 16-pair gradient). A
    // zero rows(M, j) (a pair's dB2 never reaches the weight states) adds exact zeros: skipped.
    // The copies go to buffers of the largest shape (B1, B2 and C1, C2 alternate: a resized
    // matrix would reallocate on every call).
    const long widest = std::max(g.B1.value.cols(), g.B2.value.cols());
    const long tallest = std::max(g.C1.value.rows(), g.C2.value.rows());
    Mat row_buffer(2, widest), column_buffer(tallest, 2);
    auto add_product = [&](const Mat& Nm, const Mat& M, Mat& out) {
        for (const int j : columns) {
            auto rhs = row_buffer.topLeftCorner(g.blocks[j].size, M.cols());
            rhs = rows(M, j);
            if (detail::exactly_zero(rhs)) continue;
            out.noalias() += cols(Nm, j).lazyProduct(rhs);
        }
    };
    // M <- M T^-1 in place.
    auto times_T_inverse = [&](Mat& M) {
        for (const int j : columns) {
            auto column = column_buffer.topLeftCorner(M.rows(), g.blocks[j].size);
            column.noalias() = M.lazyProduct(cols(N, j));
            cols(M, j) -= column;
        }
    };
    // M <- its diagonal blocks (A = blockdiag, dA likewise), kept side by side in a 2 x n strip.
    Mat kept(2, n);
    auto keep_diagonal_blocks = [&](Mat& M) {
        for (const ModalBlock& b : g.blocks) kept.block(0, b.offset, b.size, b.size) = M.block(b.offset, b.offset, b.size, b.size);
        M.setZero();
        for (const ModalBlock& b : g.blocks) M.block(b.offset, b.offset, b.size, b.size) = kept.block(0, b.offset, b.size, b.size);
    };
    // d(T B) = T dB + dT B needs B before it is transformed.
    for (int d = 0; d < nd; ++d)
        for (auto [dB, value] : {std::pair{&g.B1.d[d], &g.B1.value}, std::pair{&g.B2.d[d], &g.B2.value}}) {
            add_product(N, *dB, *dB);
            if (A_moves[d]) add_product(dT[d], *value, *dB);
        }
    add_product(N, g.B1.value, g.B1.value);
    add_product(N, g.B2.value, g.B2.value);
    // d(C T^-1) = (dC - (C T^-1) dT) T^-1 needs C T^-1.
    times_T_inverse(g.C1.value);
    times_T_inverse(g.C2.value);
    for (int d = 0; d < nd; ++d)
        for (auto [dC, transformed] : {std::pair{&g.C1.d[d], &g.C1.value}, std::pair{&g.C2.d[d], &g.C2.value}}) {
            if (A_moves[d])
                for (const int j : columns) cols(*dC, j).noalias() -= *transformed * cols(dT[d], j);
            times_T_inverse(*dC);
        }
    keep_diagonal_blocks(g.A.value);
    for (int d = 0; d < nd; ++d)
        if (A_moves[d]) keep_diagonal_blocks(g.A.d[d]);  // otherwise dA_g = 0 already
    g.block_diagonal = true;
    return std::move(g);
}

}  // namespace flexloc
