#!/usr/bin/env python3
"""Draws the plots of a flexloc result directory (PNG and SVG next to the data).

Called by `flexloc run/sweep/study/simulate` after they write their data and by `flexloc plot DIR`.
The kind of directory is recognized by its files:

  history.csv                 run: J history (Fig. 6.4) and design-variable history (Fig. 6.3)
  sweep.csv                   sweep: surface (Fig. 6.5) and contour (Fig. 6.6) of J over two
                              swept variables (a line plot for one); --run DIR draws that run's path
  summary.csv                 multi-start: final J of every start
  study.csv                   study: optimal locations and J against the varied value (Figs. 6.9-6.12)
  impulse.csv, frequency.csv  simulate: impulse responses (Figs. 6.13-6.16), frequency responses

Only matplotlib (Debian python3-matplotlib) and the standard library are used.
"""
import argparse
import csv
import json
import math
import os
import sys

import matplotlib

matplotlib.use("Agg")  # files only, no display
import matplotlib.pyplot as plt  # noqa: E402

# SVGs without timestamps or random ids, so redrawing the same data gives the same file.
plt.rcParams["svg.hashsalt"] = "flexloc"
plt.rcParams["svg.fonttype"] = "none"
plt.rcParams["figure.dpi"] = 100
METADATA = {"svg": {"Date": None}, "png": {"Software": None}}


def save(fig, directory, name):
    for ext in ("png", "svg"):
        fig.savefig(os.path.join(directory, f"{name}.{ext}"), bbox_inches="tight", metadata=METADATA[ext])
    plt.close(fig)


def read_csv(path):
    with open(path, newline="") as f:
        rows = list(csv.DictReader(f))
    return rows


def number(text):
    try:
        return float(text)
    except (TypeError, ValueError):
        return math.nan


def design_columns(header, last_fixed):
    """Design-variable columns: between the first column and `last_fixed` (exclusive)."""
    return header[1 : header.index(last_fixed)]


# ---------------------------------------------------------------------------------------------
def plot_run(directory):
    rows = read_csv(os.path.join(directory, "history.csv"))
    if not rows:
        return
    header = list(rows[0].keys())
    variables = design_columns(header, "J")
    it = [int(r["iteration"]) for r in rows]

    fig, ax = plt.subplots(figsize=(6, 4))
    ax.plot(it, [number(r["J"]) for r in rows], "o-", ms=3)
    ax.set_xlabel("iteration")
    ax.set_ylabel(r"$J = \mathcal{H}_2^2$")
    ax.set_title("Objective history")
    ax.grid(True, alpha=0.3)
    save(fig, directory, "J_history")

    fig, ax = plt.subplots(figsize=(6, 4))
    for v in variables:
        ax.plot(it, [number(r[v]) for r in rows], "o-", ms=3, label=v)
    ax.set_xlabel("iteration")
    ax.set_ylabel("design variable")
    ax.set_title("Actuator/sensor locations")
    ax.legend()
    ax.grid(True, alpha=0.3)
    save(fig, directory, "x_history")


def run_path(run_dir, variables):
    path = os.path.join(run_dir, "history.csv")
    if not os.path.exists(path):
        sys.exit(f"flexloc_plot: --run {run_dir}: no history.csv there")
    rows = read_csv(path)
    return [[number(r.get(v)) for r in rows] for v in variables]


def plot_sweep(directory, run_dir):
    rows = read_csv(os.path.join(directory, "sweep.csv"))
    header = list(rows[0].keys())
    variables = design_columns(header, "J")
    with open(os.path.join(directory, "sweep.json")) as f:
        meta = json.load(f)
    axes = [a["variable"] for a in meta["axes"]]
    if run_dir is None:
        run_dir = meta.get("run")

    def J(r):
        return number(r["J"]) if r["status"] == "ok" and r["closed_loop_stable"] == "1" else math.nan

    if len(axes) == 1:
        v = axes[0]
        fig, ax = plt.subplots(figsize=(6, 4))
        ax.plot([number(r[v]) for r in rows], [J(r) for r in rows], "-")
        ax.set_xlabel(v)
        ax.set_ylabel(r"$J = \mathcal{H}_2^2$")
        ax.grid(True, alpha=0.3)
        save(fig, directory, "sweep_line")
        return
    # Two (or the first two of more) swept variables: rows are in row-major order.
    va, vb = axes[0], axes[1]
    na, nb = meta["axes"][0]["count"], meta["axes"][1]["count"]
    stride = len(rows) // (na * nb)  # further axes: draw their first slice
    xs = [[number(rows[(i * nb + j) * stride][va]) for j in range(nb)] for i in range(na)]
    ys = [[number(rows[(i * nb + j) * stride][vb]) for j in range(nb)] for i in range(na)]
    zs = [[J(rows[(i * nb + j) * stride]) for j in range(nb)] for i in range(na)]
    path = run_path(run_dir, [va, vb]) if run_dir else None

    fig = plt.figure(figsize=(7, 5))
    ax = fig.add_subplot(projection="3d")
    ax.plot_surface(_arr(xs), _arr(ys), _masked(zs),
                    cmap="viridis", linewidth=0, antialiased=True)
    ax.set_xlabel(va)
    ax.set_ylabel(vb)
    ax.set_zlabel("J")
    ax.set_title(r"$J = \mathcal{H}_2^2$ over the actuator locations")
    save(fig, directory, "sweep_surface")

    fig, ax = plt.subplots(figsize=(6, 5))
    cs = ax.contour(_arr(xs), _arr(ys), _masked(zs), levels=30, cmap="viridis")
    fig.colorbar(cs, ax=ax, label="J")
    if "best" in meta:
        ax.plot(meta["best"]["x"][variables.index(va)], meta["best"]["x"][variables.index(vb)], "k*", ms=12,
                label="grid minimum")
    if path:
        ax.plot(path[0], path[1], "r.-", label="optimizer path")
        ax.plot(path[0][0], path[1][0], "rs", label="start")
    ax.set_xlabel(va)
    ax.set_ylabel(vb)
    ax.set_aspect("equal", adjustable="box")
    ax.legend(loc="best", fontsize=8)
    ax.set_title(r"$J = \mathcal{H}_2^2$ contours")
    save(fig, directory, "sweep_contour")


def _arr(values):
    import numpy

    return numpy.array(values, dtype=float)


def _masked(values):
    import numpy

    a = numpy.array(values, dtype=float)
    return numpy.ma.masked_invalid(a)


# ---------------------------------------------------------------------------------------------
def plot_multistart(directory):
    rows = read_csv(os.path.join(directory, "summary.csv"))
    ok = [r for r in rows if r["status"] == "ok"]
    fig, ax = plt.subplots(figsize=(6, 4))
    ax.bar([int(r["start"]) for r in ok], [number(r["J"]) for r in ok])
    ax.set_xlabel("start")
    ax.set_ylabel("local minimum J")
    ax.set_title("Multi-start: every local result")
    save(fig, directory, "multistart")


def plot_study(directory):
    rows = read_csv(os.path.join(directory, "study.csv"))
    if not rows:
        return
    header = list(rows[0].keys())
    key = header[1]
    variables = [h for h in header[header.index(key) + 1 : header.index("J0")] if not h.startswith("x0_")]
    ok = [r for r in rows if r["status"] == "ok"]
    values = [number(r[key]) for r in ok]
    fig, ax = plt.subplots(figsize=(6, 4))
    for v in variables:
        ax.plot(values, [number(r[v]) for r in ok], "o-", label=v)
    ax.set_xlabel(key)
    ax.set_ylabel("optimal location")
    ax.legend()
    ax.grid(True, alpha=0.3)
    save(fig, directory, "study_locations")
    fig, ax = plt.subplots(figsize=(6, 4))
    ax.plot(values, [number(r["J0"]) for r in ok], "s--", label="start")
    ax.plot(values, [number(r["J"]) for r in ok], "o-", label="optimum")
    ax.set_xlabel(key)
    ax.set_ylabel(r"$J = \mathcal{H}_2^2$")
    ax.legend()
    ax.grid(True, alpha=0.3)
    save(fig, directory, "study_J")


# ---------------------------------------------------------------------------------------------
def plot_simulate(directory):
    rows = read_csv(os.path.join(directory, "impulse.csv"))
    header = list(rows[0].keys())
    placements = sorted({r["placement"] for r in rows}, key=lambda p: (p != "start", p))
    for placement in placements:
        sub = [r for r in rows if r["placement"] == placement]
        t = [number(r["t"]) for r in sub]
        for prefix, name, title in (("z_", "impulse_outputs", "performance outputs"), ("u_", "impulse_control", "control effort")):
            cols = [h for h in header if h.startswith(prefix) or h.startswith("W" + prefix)]
            if not cols:
                continue
            fig, ax = plt.subplots(figsize=(7, 4))
            for c in cols:
                ax.plot(t, [number(r[c]) for r in sub], lw=0.8, label=c)
            ax.set_xlabel("t [s]")
            ax.set_ylabel(title)
            ax.set_title(f"Impulse response, {title}, {placement} placement")
            ax.legend(fontsize=7)
            ax.grid(True, alpha=0.3)
            save(fig, directory, f"{name}_{placement}")
    freq_path = os.path.join(directory, "frequency.csv")
    if os.path.exists(freq_path):
        rows = read_csv(freq_path)
        header = list(rows[0].keys())
        fig, ax = plt.subplots(figsize=(7, 4))
        for placement in placements:
            sub = [r for r in rows if r["placement"] == placement]
            w = [number(r["omega"]) for r in sub]
            for c in ("open_loop", "closed_loop"):
                if c in header:
                    ax.loglog(w, [number(r[c]) for r in sub], lw=0.8, label=f"{c.replace('_', ' ')}, {placement}")
        ax.set_xlabel(r"$\omega$ [rad/s]")
        ax.set_ylabel(r"$\bar\sigma(G_{zd}(j\omega))$")
        ax.set_title("Disturbance to performance output")
        ax.legend(fontsize=7)
        ax.grid(True, which="both", alpha=0.3)
        save(fig, directory, "frequency_response")
        weights = [h for h in header if h.startswith("W_")]
        if weights:
            sub = [r for r in rows if r["placement"] == placements[0]]
            w = [number(r["omega"]) for r in sub]
            fig, ax = plt.subplots(figsize=(7, 4))
            for c in weights:
                ax.loglog(w, [number(r[c]) for r in sub], label=c)
            ax.set_xlabel(r"$\omega$ [rad/s]")
            ax.set_ylabel("|W(jw)|")
            ax.set_title("Weighting filters")
            ax.legend(fontsize=7)
            ax.grid(True, which="both", alpha=0.3)
            save(fig, directory, "weights")


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("directory")
    parser.add_argument("--run", help="sweep: run directory whose optimizer path is drawn")
    args = parser.parse_args()
    d = args.directory
    drawn = False
    if os.path.exists(os.path.join(d, "sweep.csv")):
        plot_sweep(d, args.run)
        drawn = True
    if os.path.exists(os.path.join(d, "history.csv")):
        plot_run(d)
        drawn = True
    if os.path.exists(os.path.join(d, "summary.csv")):
        plot_multistart(d)
        drawn = True
    if os.path.exists(os.path.join(d, "study.csv")):
        plot_study(d)
        drawn = True
    if os.path.exists(os.path.join(d, "impulse.csv")):
        plot_simulate(d)
        drawn = True
    if not drawn:
        sys.exit(f"flexloc_plot: {d} holds no flexloc results")


if __name__ == "__main__":
    main()
