#!/usr/bin/env python3
"""Fig. 6.6 from Python: J = H2^2 of the Sec. 6.1.1 beam over both pair locations (contour plot),
with the path of scipy.optimize's L-BFGS-B driven by flexloc's exact gradient.

    PYTHONPATH=build/lib/python3/dist-packages /usr/bin/python3 examples/python/fig_6_6.py [-o out/python] [--points 37]

Notebook style: each block below is one cell.
"""
import argparse
import concurrent.futures
import os

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import scipy.optimize  # noqa: E402

import flexloc  # noqa: E402

parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
parser.add_argument("-o", "--output", default="out/python", help="directory of the figure")
parser.add_argument("--points", type=int, default=37, help="grid points per axis")
parser.add_argument("--config", default="configs/thesis/beam_6_1.toml")
args = parser.parse_args()

# --- the case: Sec. 6.1.1 beam, coprime_improved controller (Table 6.2 weights) ---------------
case = flexloc.load(args.config)
print("design variables", case.variables, "start", case.x0)

# --- J over the grid: two threads evaluate at once (flexloc releases the GIL) ------------------
grid = np.linspace(0.05, 0.95, args.points)


def J(point):
    try:
        return case.evaluate(np.array(point), gradient=False).J
    except flexloc.NumericalError:  # e.g. both pairs on a node: no stabilizing design
        return np.nan


points = [(a, b) for b in grid for a in grid]
with concurrent.futures.ThreadPoolExecutor(max_workers=2) as pool:
    values = np.array(list(pool.map(J, points))).reshape(len(grid), len(grid))

# --- scipy.optimize with flexloc's gradient --------------------------------------------------
path = [case.x0.copy()]


def objective(x):
    ev = case.evaluate(x)
    return ev.J, ev.gradient


lower, upper = case.bounds
result = scipy.optimize.minimize(objective, case.x0, jac=True, method="L-BFGS-B",
                                 bounds=list(zip(lower, upper)), callback=lambda x: path.append(x.copy()))
path = np.array(path)
print(f"L-BFGS-B: x* = {result.x}, J* = {result.fun:.9g}, {result.nit} iterations, {result.nfev} evaluations")

# --- the contour plot (Fig. 6.6) -------------------------------------------------------------
fig, ax = plt.subplots(figsize=(6, 5))
levels = np.geomspace(np.nanmin(values), np.nanmax(values), 30)
cs = ax.contour(grid, grid, values, levels=levels, norm=matplotlib.colors.LogNorm(), cmap="viridis")
fig.colorbar(cs, ax=ax, label="J = H2^2")
ax.plot(path[:, 0], path[:, 1], "r.-", label="L-BFGS-B (scipy) with flexloc's gradient")
ax.plot(*result.x, "r*", markersize=12)
ax.set_xlabel(f"{case.variables[0]} [L]")
ax.set_ylabel(f"{case.variables[1]} [L]")
ax.set_title("J versus actuator locations (Fig. 6.6)")
ax.legend(loc="upper right", fontsize=8)
os.makedirs(args.output, exist_ok=True)
out = os.path.join(args.output, "fig_6_6.png")
fig.savefig(out, dpi=120)
print("wrote", out)
