// `flexloc check-gradient` on the Sec. 6.2 plate (plate_fe, point pair, 50 modes): the square
// simply supported plate, whose w_mn / w_nm pairs are split only by the mesh asymmetry of the pair
// and disturbance lines; a non-square variant; and the (nearly) exactly repeated pairs of
// symmetric meshes, where J of a mode-by-mode controller is refused with the modes named and J of
// the exact controller is differentiated by the degenerate-pair method (plate_fe README).
#include "cli_runner.hpp"

#include <gtest/gtest.h>

#include <string>

using flexloc::e2e::run_cli;

namespace {

const std::string kPlate = "configs/thesis/plate_6_2.toml";
// Uniform 6 x 6 mesh with the disturbance at the centre: pairs on base-mesh nodes keep the mesh
// symmetric about both mid-lines and the diagonals, so w_12 = w_21 to rounding (relative gap ~1e-14);
// 11 modes keep the w_mn / w_nm pair at modes 12-13 out of the retained set.
const std::string kSymmetric =
    " --set structure.elements_x=6 --set structure.elements_y=6 --set disturbance[1].x=1.2 "
    "--set disturbance[1].y=1.2 --set structure.modes=11";

void expect_gradient_ok(const std::string& args) {
    const auto r = run_cli("check-gradient " + kPlate + " --json " + args);
    ASSERT_EQ(r.exit_code, 0) << args << "\n" << r.out << r.err;
    EXPECT_LE(r.json()["normwise_rel_error"].get<double>(), 1e-6) << args << "\n" << r.out;
}

void expect_refused(const flexloc::e2e::CliResult& r, std::initializer_list<const char*> parts) {
    EXPECT_EQ(r.exit_code, 3) << r.out << r.err;
    for (const char* p : parts) EXPECT_NE(r.err.find(p), std::string::npos) << "missing '" << p << "' in: " << r.err;
}

}  // namespace

TEST(PlateGradient, SquareSimplySupportedPlateAtSeveralPoints) {
    // measured 1.4e-9, 2.4e-9, 1.8e-10, 5.3e-9 (coprime_improved, sparse eigen path)
    for (const char* x : {"0.6,1.56", "1.53,0.77", "0.93,1.71", "2.0,0.3"}) expect_gradient_ok(std::string("--x ") + x);
}

TEST(PlateGradient, NonSquarePlateAtSeveralPoints) {
    // 2.4 m x 1.9 m, disturbance at (0.5 L1, 0.8 L2); measured 1.0e-9, 2.0e-9, 1.3e-9
    for (const char* x : {"0.6,1.56", "1.53,0.77", "0.37,0.41"})
        expect_gradient_ok(std::string("--set structure.length_y=1.9 --set disturbance[1].y=1.52 --x ") + x);
}

TEST(PlateGradient, MirrorSymmetricDesignIsRefusedNamingTheModes) {
    // Pair at (1.92, 1.2) mirrors the disturbance at (1.2, 1.92): the x and y mesh lines coincide,
    // the mesh is symmetric about the diagonal and w_5, w_6 differ by 2e-8 relative only.
    const auto r = run_cli("check-gradient " + kPlate + " --x 1.92,1.2");
    expect_refused(r, {"repeated_eigenvalues", "modes 5 and 6", "relative gap", "coprime_improved", "kink",
                       "degenerate_pair"});
}

TEST(PlateGradient, ExactlyRepeatedPairModeByModeControllerIsRefused) {
    const auto r = run_cli("check-gradient " + kPlate + kSymmetric + " --x 0.8,0.4");
    expect_refused(r, {"repeated_eigenvalues", "modes 2 and 3", "not unique"});
}

TEST(PlateGradient, ExactlyRepeatedPairStraddlingTheLastModeIsRefused) {
    const auto r = run_cli("check-gradient " + kPlate + kSymmetric + " --set structure.modes=12 --x 0.8,0.4");
    expect_refused(r, {"repeated_eigenvalues", "modes 12 and 13", "keep 11 or 13 modes"});
}

TEST(PlateGradient, ExactlyRepeatedPairDegeneratePairMethodWithTheExactController) {
    // coprime_exact's J depends on the plant's transfer function only (exact Riccati solutions), so it
    // is invariant to a rotation of the repeated modes; here the pair and mesh lines keep a mirror
    // symmetry in each direction, the design variables split the pairs in one common basis and the
    // degenerate-pair method gives the exact gradient (measured 4.1e-10, 7.0e-10, 8.3e-10).
    for (const char* x : {"0.8,0.4", "0.8,0.8", "1.6,0.4"})
        expect_gradient_ok(kSymmetric + " --set structure.repeated_modes=\"degenerate_pair\" --set controller.plugin=coprime_exact --x " + x);
}
