# The Python module: evaluate/gradient bit for bit against `flexloc eval --json`, plants and the
# closed loop as dicts, --set overrides, errors as exceptions with the CLI's messages, two threads.
import concurrent.futures
import json

import numpy as np
import pytest
import scipy.optimize

import flexloc
from conftest import cli, cli_json, config, h2_squared

BEAM = config("beam_6_1.toml")
PLATE = config("plate_6_2.toml")


@pytest.fixture(scope="module")
def beam():
    return flexloc.load(BEAM)


def test_case_attributes(beam):
    v = cli_json("validate", BEAM)
    assert beam.variables == v["variables"]
    assert np.array_equal(beam.x0, np.array(v["x0"]))
    lower, upper = beam.bounds
    assert lower.shape == upper.shape == (2,) and np.all(lower < beam.x0) and np.all(beam.x0 < upper)
    assert beam.controller == "coprime_improved" and beam.structure == "beam_modal"


@pytest.mark.parametrize("cfg,x,sets", [(BEAM, None, {}), (BEAM, [0.3, 0.6], {}),
                                        (BEAM, [0.2, 0.45], {"controller.plugin": "coprime_exact", "controller.alpha": 30}),
                                        (PLATE, None, {})])
def test_evaluate_is_bit_for_bit_the_cli(cfg, x, sets):
    case = flexloc.load(cfg, set=sets)
    args = [a for k, v in sets.items() for a in ("--set", f"{k}={v}")]
    if x is not None:
        args += ["--x", ",".join(repr(v) for v in x)]
    want = cli_json("eval", cfg, *args)
    ev = case.evaluate(None if x is None else np.array(x), report=True)
    assert ev.J == want["J"]
    assert np.array_equal(ev.gradient, np.array(want["gradient"]))
    assert ev.closed_loop_stable == want["closed_loop_stable"]
    for k, v in ev.scalars.items():
        assert v == want[k], k
    assert case.evaluate(None if x is None else np.array(x), gradient=False).gradient is None


def test_tables_and_notes_are_the_cli_s(beam):
    # The objective's labelled tables (coprime: Tables 6.3-6.5) and notes, as `eval --tables --json` has them.
    want = cli_json("eval", BEAM, "--tables")
    ev = beam.evaluate(tables=True, report=True)
    assert ev.notes == want["notes"] and len(ev.notes) > 0
    assert sorted(ev.tables) == sorted(want["tables"]) and "table_6_3" in ev.tables
    for key, t in ev.tables.items():
        w = want["tables"][key]
        assert t.title == w["title"] and t.columns == w["columns"] and t.rows == w["rows"]
        assert np.array_equal(t.values, np.array(w["values"])), key
    assert beam.evaluate(tables=False).tables == {}


def test_plant_and_closed_loop(beam):
    x = np.array([0.3, 0.6])
    p = beam.plant(x)
    bd = beam.plant(x, block_diagonal=True, derivatives=True)
    n = p["A"].shape[0]
    assert bd["A"].shape == (n, n) and bd["dA"].shape == (2, n, n) and len(p["state_labels"]) == n
    assert np.count_nonzero(bd["A"] - np.diag(np.diag(bd["A"], 1), 1) - np.diag(np.diag(bd["A"], -1), -1)
                            - np.diag(np.diag(bd["A"]))) == 0
    assert p["modal"]["omega"].shape == (10,)
    cl = beam.closed_loop(x)
    J = beam.evaluate(x, gradient=False).J
    assert cl["J"] == J
    assert abs(h2_squared(cl["A"], cl["B"], cl["C"]) - J) <= 1e-9 * J
    K = cl["controller"]
    assert K["A"].shape == (n, n) and K["B"].shape == (n, 2) and K["C"].shape == (2, n)
    assert cl["input_labels"] == p["w_labels"]
    everything = beam.export(x)
    assert everything["J"] == J and "plant_bd" in everything and "K" in everything


def test_export_file_from_python(beam, tmp_path):
    from conftest import load_mat
    path = tmp_path / "x.mat"
    tree = beam.export(path=str(path))
    m = load_mat(str(path))
    assert m["J"] == tree["J"] and np.array_equal(m["cl"]["A"], tree["cl"]["A"])


def test_bad_config_raises_with_the_cli_message(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text(open(BEAM).read().replace("alpha = 100.0", "alpah = 100.0"))
    with pytest.raises(flexloc.ConfigError) as info:
        flexloc.load(str(bad))
    r = cli("validate", str(bad), check=False)
    assert r.returncode == 2
    assert r.stderr.strip() == "flexloc: config error: " + str(info.value)
    assert str(bad) in str(info.value) and "alpah" in str(info.value)
    assert info.value.file == str(bad) and info.value.line > 0 and "alpah" in info.value.key
    with pytest.raises(flexloc.ConfigError) as info:
        flexloc.load(BEAM, set={"controller.beta": -1})
    assert "controller.beta" in str(info.value)
    assert isinstance(info.value, flexloc.Error) and isinstance(info.value, RuntimeError)


def test_numerical_and_range_errors(beam):
    with pytest.raises(flexloc.Error, match="outside its bounds"):
        beam.evaluate(np.array([0.3, 7.0]))
    with pytest.raises(flexloc.Error, match="expected 2"):
        beam.evaluate(np.array([0.3]))
    # Both pairs on a node of every even mode... a pair at the support reaches no mode: unstable.
    lower, _ = beam.bounds
    try:
        beam.evaluate(np.array([lower[0], lower[1]]))
    except flexloc.NumericalError as e:
        assert e.condition and str(e)


def test_two_threads_evaluate_one_case_at_once(beam):
    xs = [np.array([a, b]) for a in (0.2, 0.3, 0.4) for b in (0.5, 0.6, 0.7)]
    serial = [beam.evaluate(x) for x in xs]
    with concurrent.futures.ThreadPoolExecutor(max_workers=2) as pool:
        parallel = list(pool.map(beam.evaluate, xs * 3))
    for i, ev in enumerate(parallel):
        want = serial[i % len(xs)]
        assert ev.J == want.J and np.array_equal(ev.gradient, want.gradient)


def test_plugins_lists_every_kind():
    plugins = flexloc.plugins()
    names = {(p["kind"], p["name"]) for p in plugins}
    assert ("controller", "coprime_improved") in names and ("structure", "plate_fe") in names
    assert ("optimizer", "ipopt") in names
    alpha = [q for p in plugins if p["name"] == "coprime_improved" for q in p["parameters"] if q["name"] == "alpha"]
    assert alpha and alpha[0]["type"] == "real"


def test_scipy_lbfgsb_with_flexloc_gradient_reaches_the_beam_optimum(beam):
    def fun(x):
        ev = beam.evaluate(x)
        return ev.J, ev.gradient
    lower, upper = beam.bounds
    r = scipy.optimize.minimize(fun, beam.x0, jac=True, method="L-BFGS-B", bounds=list(zip(lower, upper)))
    # Sec. 6.1.1, Fig. 6.3: both pairs at the disturbance, 0.35 L.
    assert np.all(np.abs(r.x - 0.35) <= 0.005), r.x
    assert r.fun < beam.evaluate(beam.x0, gradient=False).J


def test_optimize_reaches_the_optimum_of_flexloc_run(beam, tmp_path):
    from conftest import load_mat
    run_dir = tmp_path / "run"
    want = cli_json("run", BEAM, "-o", str(run_dir), "--no-plots")
    got = beam.optimize()
    assert np.array_equal(got["x"], np.array(want["x"])) and got["J"] == want["J"]
    assert got["iterations"] == want["iterations"] and got["stop_reason"] == want["stop_reason"]
    assert got["history"]["x"].shape == (len(got["history"]["J"]), 2)
    assert np.all(np.abs(got["x"] - 0.35) <= 0.005)
    # run's exports of its start and its optimum
    start, optimum = load_mat(str(run_dir / "start.mat")), load_mat(str(run_dir / "optimum.mat"))
    assert start["J"] == want["J0"] and optimum["J"] == want["J"]
    assert np.array_equal(np.ravel(optimum["x"]), np.array(want["x"]))


def test_optimize_with_another_optimizer_and_its_parameters(beam):
    r = beam.optimize(optimizer="ipopt", x0=np.array([0.25, 0.65]))
    assert r["optimizer"] == "ipopt" and np.all(np.abs(r["x"] - 0.35) <= 0.005)
    short = beam.optimize(max_iterations=2)
    assert short["iterations"] <= 2 and not short["converged"]
    with pytest.raises(flexloc.ConfigError, match="optimizer.bogus"):
        beam.optimize(bogus=1)
