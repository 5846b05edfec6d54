# Shared helpers of the Python tests: the flexloc CLI (FLEXLOC_CLI, set by CTest), MAT files read
# back with SciPy, the closed-loop H2^2 from SciPy's Lyapunov solver.
import json
import os
import subprocess

import numpy as np
import pytest
import scipy.io
import scipy.linalg

CLI = os.environ.get("FLEXLOC_CLI", "build/bin/flexloc")
SOURCE_DIR = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", "..", ".."))


def config(name):
    return os.path.join(SOURCE_DIR, "configs", "thesis", name)


def cli(*args, check=True):
    """Runs `flexloc ARGS` from the source directory; returns the CompletedProcess."""
    r = subprocess.run([CLI, *args], cwd=SOURCE_DIR, capture_output=True, text=True)
    if check and r.returncode != 0:
        raise AssertionError(f"flexloc {' '.join(args)} exited {r.returncode}: {r.stderr}")
    return r


def cli_json(*args):
    return json.loads(cli(*args, "--json").stdout)


def _from_mat(v):
    """scipy.io.loadmat's objects (squeeze_me=False, struct_as_record=False) as dicts, lists,
    str, float and 2-D (or 3-D) arrays."""
    if isinstance(v, scipy.io.matlab.mat_struct):
        return {k: _from_mat(getattr(v, k)) for k in v._fieldnames}
    if isinstance(v, np.ndarray):
        if v.dtype.kind == "U":
            return "".join(v.ravel().tolist())
        if v.dtype == object:
            if v.size == 1 and isinstance(v.flat[0], scipy.io.matlab.mat_struct):
                return _from_mat(v.flat[0])  # a struct; a cell array holds arrays
            return [_from_mat(e) for e in v.ravel(order="F")]
        if v.ndim == 2 and v.shape == (1, 1):
            return float(v[0, 0])
        return v
    return v


def load_mat(path):
    raw = scipy.io.loadmat(path, squeeze_me=False, struct_as_record=False, chars_as_strings=True)
    return {k: _from_mat(v) for k, v in raw.items() if not k.startswith("__")}


def h2_squared(A, B, C, refinements=2):
    """||C (sI - A)^-1 B||_2^2 = trace(C L C') with A L + L A' + B B' = 0 (3.21), by SciPy.

    SciPy's Bartels-Stewart solve alone is accurate only to ~cond * eps: on the H-inf loop closed
    from the exported plant and controller (|A_K| ~ 3.5e9 next to slow modes) that was 2.5e-8 ..
    8.4e-8 relative, and it moved by ~3e-7 when x moved by one ulp. Each refinement step forms the
    residual A L + L A' + B B' in long double and solves for its correction with the same solver,
    which brings such a loop to ~1e-9 (measured: 1e-10 .. 2e-9 on beam_6_1_hinf)."""
    L = scipy.linalg.solve_continuous_lyapunov(A, -B @ B.T)
    A_ld, C_ld, L_ld = A.astype(np.longdouble), C.astype(np.longdouble), L.astype(np.longdouble)
    BB_ld = B.astype(np.longdouble) @ B.T.astype(np.longdouble)
    for _ in range(refinements):
        residual = A_ld @ L_ld + L_ld @ A_ld.T + BB_ld
        correction = scipy.linalg.solve_continuous_lyapunov(A, -np.array(residual, dtype=float))
        L_ld = L_ld + correction.astype(np.longdouble)
        L_ld = (L_ld + L_ld.T) / 2
    return float(np.trace(C_ld @ L_ld @ C_ld.T))


@pytest.fixture
def export_mat(tmp_path):
    """export_mat(config, *args) -> the .mat export read back with scipy.io.loadmat."""
    def run(cfg, *args, name="export.mat"):
        out = tmp_path / name
        cli("export", cfg, "-o", str(out), *args)
        return load_mat(str(out))
    return run
