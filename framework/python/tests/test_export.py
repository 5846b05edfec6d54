# `flexloc export`: the .mat file read back with SciPy. The closed-loop H2^2 recomputed from the
# exported A, B, C equals flexloc's J; the generalized plant's transfer function equals the one
# rebuilt from the exported modal plant and weights; labels and shapes are consistent.
import json

import numpy as np
import pytest

from conftest import cli, config, export_mat, h2_squared, load_mat  # noqa: F401

CASES = {
    "beam_6_1-coprime_improved": (config("beam_6_1.toml"), []),
    "beam_6_1-coprime_exact": (config("beam_6_1.toml"), ["--set", "controller.plugin=coprime_exact"]),
    "plate_6_2": (config("plate_6_2.toml"), []),
}


@pytest.mark.parametrize("name", CASES)
def test_h2_from_exported_closed_loop_equals_J(name, export_mat):
    cfg, args = CASES[name]
    m = export_mat(cfg, *args)
    cl = m["cl"]
    J = h2_squared(cl["A"], cl["B"], cl["C"])
    assert abs(J - m["J"]) <= 1e-9 * m["J"], (J, m["J"])
    assert np.all(cl["D"] == 0)
    # J is the same number `flexloc eval` prints.
    ev = json.loads(cli("eval", cfg, *args, "--json").stdout)
    assert m["J"] == ev["J"]
    assert np.array_equal(m["gradient"].ravel(), np.array(ev["gradient"]))


def transfer(A, B, C, D, s):
    return C @ np.linalg.solve(s * np.eye(A.shape[0]) - A, B) + D


def weight(tf, s):
    return np.polyval(np.ravel(tf["num"]), s) / np.polyval(np.ravel(tf["den"]), s)


def plant_from_modal(modal, weights, s):
    """P(s) of (2.51)-(2.60) from the first modal form (DESIGN.md 2): w = [d; n], u; z = [W_in u;
    W_er e], y = -(rate + W_sn n)."""
    w = np.ravel(modal["omega"])
    zeta = np.ravel(modal["zeta"])
    N = w.size
    A = np.zeros((2 * N, 2 * N))
    for i in range(N):
        A[2 * i:2 * i + 2, 2 * i:2 * i + 2] = [[0, w[i]], [-w[i], -2 * zeta[i] * w[i]]]
    def force(P):  # N x m participation -> B rows [0; b / w]
        B = np.zeros((2 * N, P.shape[1]))
        B[1::2, :] = P / w[:, None]
        return B
    Bd, Bu = force(modal["disturbance_input"]), force(modal["control_input"])
    Ce = np.zeros((modal["error_output"].shape[0], 2 * N))
    Ce[:, 0::2] = modal["error_output"]
    Cy = np.zeros((modal["sensor_output"].shape[0], 2 * N))
    Cy[:, 1::2] = modal["sensor_output"] * w[None, :]
    G = lambda B: np.linalg.solve(s * np.eye(2 * N) - A, B)  # noqa: E731
    Wd = np.diag([weight(t, s) for t in weights["disturbance"]])
    We = np.diag([weight(t, s) for t in weights["error"]])
    Wu = np.diag([weight(t, s) for t in weights["control"]])
    Ws = np.diag([weight(t, s) for t in weights["sensor_noise"]])
    nd, nu, ne = Bd.shape[1], Bu.shape[1], Ce.shape[0]
    P11 = np.block([[np.zeros((nu, nd)), np.zeros((nu, nu))], [We @ Ce @ G(Bd) @ Wd, np.zeros((ne, nu))]])
    P12 = np.vstack([Wu, We @ Ce @ G(Bu)])
    P21 = np.hstack([-Cy @ G(Bd) @ Wd, -Ws])
    P22 = -Cy @ G(Bu)
    return np.block([[P11, P12], [P21, P22]])


@pytest.mark.parametrize("name", ["beam_6_1-coprime_improved", "plate_6_2"])
def test_generalized_plant_transfer_function_from_modal_plant_and_weights(name, export_mat):
    cfg, args = CASES[name]
    m = export_mat(cfg, *args)
    for s in 1j * np.array([0.3, 2.0, 7.5, 40.0, 300.0]):
        expected = plant_from_modal(m["modal"], m["weights"], s)
        for key in ("plant", "plant_bd"):
            p = m[key]
            got = transfer(p["A"], p["B"], p["C"], p["D"], s)
            # Relative to the largest entry: the modal sum and the block-diagonalized realization
            # round differently near the lightly damped (zeta = 0.001) resonances.
            assert np.max(np.abs(got - expected)) <= 1e-9 * np.max(np.abs(expected)), (key, s)


@pytest.mark.parametrize("name", CASES)
def test_labels_and_shapes(name, export_mat):
    cfg, args = CASES[name]
    m = export_mat(cfg, *args)
    nx = len(m["variables"])
    assert m["x"].shape == (nx, 1) and m["gradient"].shape == (nx, 1)
    for key in ("plant", "plant_bd"):
        p = m[key]
        n = p["A"].shape[0]
        assert len(p["state_labels"]) == n
        assert p["B1"].shape == (n, len(p["w_labels"])) and p["B2"].shape == (n, len(p["u_labels"]))
        assert p["C1"].shape == (len(p["z_labels"]), n) and p["C2"].shape == (len(p["y_labels"]), n)
        assert p["B"].shape[1] == len(p["input_labels"]) and p["C"].shape[0] == len(p["output_labels"])
        assert p["input_labels"] == p["w_labels"] + p["u_labels"]
        N = np.ravel(m["modal"]["omega"]).size
        assert p["state_labels"][:2 * N:2] == [f"mode{i + 1}.q" for i in range(N)]
        assert p["physical_states"] == 2 * N
    assert m["plant_bd"]["block_diagonal"] == 1.0
    K, cl, p = m["K"], m["cl"], m[m["K"]["plant"]]
    nk = K["A"].shape[0]
    assert K["B"].shape == (nk, len(p["y_labels"])) and K["C"].shape == (len(p["u_labels"]), nk)
    assert K["input_labels"] == p["y_labels"] and K["output_labels"] == p["u_labels"]
    assert len(cl["state_labels"]) == cl["A"].shape[0] == p["A"].shape[0] + nk
    assert cl["input_labels"] == p["w_labels"] and cl["output_labels"] == p["z_labels"]
    # The closed loop (4.75) from the exported plant and controller.
    Ac = np.block([[p["A"], p["B2"] @ K["C"]], [K["B"] @ p["C2"], K["A"]]])
    Bc = np.vstack([p["B1"], K["B"] @ p["D21"]])
    Cc = np.hstack([p["C1"], p["D12"] @ K["C"]])
    for got, want in ((Ac, cl["A"]), (Bc, cl["B"]), (Cc, cl["C"])):
        assert np.max(np.abs(got - want)) <= 1e-12 * np.max(np.abs(want))
    assert "gamma" in m and "gamma_min" in m and m["gamma"] >= m["gamma_min"]


def test_hinf_controller_closes_the_same_loop(export_mat):
    # The H-inf closed loop is exported in (x, e) coordinates; the loop closed from the exported
    # plant and the central controller A_K..D_K has the same H2^2.
    m = export_mat(config("beam_6_1_hinf.toml"))
    K, p = m["K"], m[m["K"]["plant"]]
    Ac = np.block([[p["A"] + p["B2"] @ K["D"] @ p["C2"], p["B2"] @ K["C"]], [K["B"] @ p["C2"], K["A"]]])
    Bc = np.vstack([p["B1"], K["B"] @ p["D21"]])
    Cc = np.hstack([p["C1"], p["D12"] @ K["C"]])
    # Tolerance: the two realizations are related by a similarity; this loop is badly scaled
    # (|A_K| ~ 3.5e9), and even the refined reference (conftest.h2_squared) is good only to
    # ~2e-9 relative here, so 1e-8 (it was 1e-7 with SciPy's unrefined solve, which gave 8.4e-8).
    assert abs(h2_squared(Ac, Bc, Cc) - m["J"]) <= 1e-8 * m["J"]


def test_json_export_has_the_mat_numbers(tmp_path, export_mat):
    cfg = config("beam_6_1.toml")
    m = export_mat(cfg, "--x", "0.3,0.6")
    cli("export", cfg, "--x", "0.3,0.6", "-o", str(tmp_path / "e.json"))
    j = json.loads((tmp_path / "e.json").read_text())
    assert j["J"] == m["J"] and j["variables"] == m["variables"]
    assert np.array_equal(np.array(j["cl"]["A"]), m["cl"]["A"])
    assert np.array_equal(np.array(j["x"]), np.ravel(m["x"])) and list(j["x"]) == [0.3, 0.6]
    assert j["plant_bd"]["state_labels"] == m["plant_bd"]["state_labels"]


def test_derivatives_match_central_differences(tmp_path, export_mat):
    cfg = config("beam_6_1.toml")
    x, h = np.array([0.3, 0.6]), 1e-6
    d = export_mat(cfg, "--x", "0.3,0.6", "--derivatives")
    for key in ("plant", "plant_bd"):
        dA = d[key]["dA"]
        assert dA.shape == d[key]["A"].shape + (2,)
        for k in range(2):
            xp, xm = x.copy(), x.copy()
            xp[k] += h
            xm[k] -= h
            Ap = export_mat(cfg, "--x", ",".join(map(repr, xp)), name="p.mat")[key]
            Am = export_mat(cfg, "--x", ",".join(map(repr, xm)), name="m.mat")[key]
            for M in ("A", "B1", "B2", "C2"):
                fd = (Ap[M] - Am[M]) / (2 * h)
                an = d[key]["d" + M][:, :, k]
                # Central differences at h = 1e-6: truncation ~h^2, rounding ~1e-16/h.
                assert np.max(np.abs(an - fd)) <= 1e-6 * max(1.0, np.max(np.abs(an))), (key, M, k)
    assert d["modal"]["d_omega"].shape == (np.ravel(d["modal"]["omega"]).size, 2)


def test_bad_output_name_is_a_usage_error(tmp_path):
    r = cli("export", config("beam_6_1.toml"), "-o", str(tmp_path / "e.txt"), check=False)
    assert r.returncode == 2 and ".mat" in r.stderr and ".json" in r.stderr
