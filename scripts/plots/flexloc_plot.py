#!/usr/bin/env python3
"""Draws the plots of a flexloc result directory (PNG at 200 dpi and SVG next to the data).

Called by `flexloc run/sweep/study/simulate/compare` after they write their data and by
`flexloc plot DIR`. The kind of directory is recognized by its files:

  history.csv                 run: J history (Fig. 6.4) and design-variable history (Fig. 6.3)
  sweep.csv                   sweep: surface (Fig. 6.5) and contour (Fig. 6.6) of J over two
                              swept variables (a line plot for one); --run DIR draws that run's path
  summary.csv                 multi-start: final J of every start
  study.csv                   study: optimal locations and J against the varied value (Figs. 6.9-6.12)
  impulse.csv, frequency.csv  simulate: impulse responses (Figs. 6.13-6.16), singular values
  compare.json                compare: J against objective evaluations for every optimizer

The case file copied into the directory (config.toml) gives the disturbance positions (marked on
location plots) and the actuator kind (force [N] or patch voltage [V]). Only matplotlib, NumPy
(Debian python3-matplotlib) and the standard library are used.
"""
import argparse
import csv
import json
import math
import os
import re
import signal
import sys

try:
    import tomllib
except ImportError:  # Python < 3.11: no config-derived annotations
    tomllib = None

import matplotlib

matplotlib.use("Agg")  # files only, no display
import matplotlib.pyplot as plt  # noqa: E402
import matplotlib.ticker  # noqa: E402
import numpy as np  # noqa: E402

# SVGs without timestamps or random ids, so redrawing the same data gives the same file.
plt.rcParams["svg.hashsalt"] = "flexloc"
plt.rcParams["svg.fonttype"] = "none"
plt.rcParams["figure.dpi"] = 100
plt.rcParams["savefig.dpi"] = 200  # PNGs sharp enough for a paper; the SVGs are vector
plt.rcParams["font.size"] = 10
plt.rcParams["legend.fontsize"] = 8
plt.rcParams["axes.titlesize"] = 11
METADATA = {"svg": {"Date": None}, "png": {"Software": None}}
J_LABEL = r"$J = \Vert G_{zw} \Vert_2^2$"


def save(fig, directory, name):
    for ext in ("png", "svg"):
        fig.savefig(os.path.join(directory, f"{name}.{ext}"), bbox_inches="tight", pad_inches=0.15,
                    metadata=METADATA[ext])
    plt.close(fig)


def read_csv(path):
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def number(text):
    try:
        return float(text)
    except (TypeError, ValueError):
        return math.nan


def design_columns(header, last_fixed):
    """Design-variable columns: between the first column and `last_fixed` (exclusive)."""
    return header[1 : header.index(last_fixed)]


# --- labels ----------------------------------------------------------------------------------
def variable_label(name):
    """'pair2.x' -> 'pair 2: x [m]'; 'x1' -> 'x1 [m]'. Design variables are positions in metres."""
    m = re.fullmatch(r"([A-Za-z_]+?)(\d+)\.([A-Za-z_]+)", name)
    if m:
        return f"{m.group(1)} {m.group(2)}: {m.group(3)} [m]"
    return f"{name} [m]"


def variable_legend(name):
    m = re.fullmatch(r"([A-Za-z_]+?)(\d+)\.([A-Za-z_]+)", name)
    return f"{m.group(1)} {m.group(2)}, {m.group(3)}" if m else name


def _where(tag):
    """'pair1' -> 'pair 1', 'd2' -> 'disturbance 2'."""
    m = re.fullmatch(r"([A-Za-z_]+?)(\d+)", tag)
    if not m:
        return tag
    kind = {"d": "disturbance", "n": "noise"}.get(m.group(1), m.group(1))
    return f"{kind} {m.group(2)}"


def output_legend(column):
    """CSV columns of simulate -> readable legends: 'z_w(pair1)' -> 'w at pair 1',
    'u_pair1@d2' -> 'u of pair 1, from disturbance 2', 'Wz_...' keeps 'weighted'."""
    base, _, source = column.partition("@")
    weighted = base.startswith("W")
    if weighted:
        base = base[1:]
    kind, _, rest = base.partition("_")
    if kind == "u":
        text = f"u of {_where(rest)}"
    else:
        m = re.fullmatch(r"(\w+)\((\w+)\)", rest)
        text = f"{m.group(1)} at {_where(m.group(2))}" if m else rest
    if weighted:
        text = "weighted " + text
    if source:
        text += f", from {_where(source)}"
    return text


def weight_legend(column):
    """'W_dist1' -> 'W_dist,1 (disturbance 1)' in mathtext."""
    m = re.fullmatch(r"W_(dist|er|in|sn)(\d*)", column)
    if not m:
        return column
    names = {"dist": "disturbance", "er": "error", "in": "control input", "sn": "sensor noise"}
    sub = m.group(1) + (f",{m.group(2)}" if m.group(2) else "")
    text = rf"$W_{{\mathrm{{{sub}}}}}$ ({names[m.group(1)]}"
    return text + (f" {m.group(2)})" if m.group(2) else ")")


# --- the case file next to the data ----------------------------------------------------------
def load_config(directory):
    path = os.path.join(directory, "config.toml")
    if tomllib is None or not os.path.exists(path):
        return {}
    try:
        with open(path, "rb") as f:
            return tomllib.load(f)
    except (OSError, ValueError):
        return {}


def disturbance_positions(config):
    """[(x, y or None)] of every [[disturbance]] entry."""
    out = []
    for d in config.get("disturbance", []):
        if "position" in d:
            out.append((float(d["position"]), None))
        elif "x" in d:
            out.append((float(d["x"]), float(d["y"]) if "y" in d else None))
    return out


def control_unit(config):
    acts = config.get("actuator", [])
    return "V" if any(a.get("type") == "patch" for a in acts) else "N"


def mark_disturbances_1d(ax, config, axis="y"):
    """Horizontal (axis='y') or vertical lines at the disturbance positions of a beam."""
    first = True
    for x, y in disturbance_positions(config):
        if y is not None:
            continue
        label = "disturbance" if first else None
        if axis == "y":
            ax.axhline(x, color="0.4", ls=":", lw=1.2, label=label)
        else:
            ax.axvline(x, color="0.4", ls=":", lw=1.2, label=label)
        first = False


def values_span_decades(values):
    v = [x for x in values if x > 0 and math.isfinite(x)]
    return len(v) == len(values) and len(v) > 1 and max(v) / min(v) >= 20.0


# ---------------------------------------------------------------------------------------------
def plot_run(directory):
    rows = read_csv(os.path.join(directory, "history.csv"))
    if not rows:
        return
    config = load_config(directory)
    header = list(rows[0].keys())
    variables = design_columns(header, "J")
    it = [int(r["iteration"]) for r in rows]

    fig, ax = plt.subplots(figsize=(6, 4))
    ax.plot(it, [number(r["J"]) for r in rows], "o-", ms=3)
    ax.set_xlabel("iteration")
    ax.set_ylabel(J_LABEL)
    ax.set_title("Objective history")
    ax.grid(True, alpha=0.3)
    save(fig, directory, "J_history")

    fig, ax = plt.subplots(figsize=(6, 4))
    for v in variables:
        ax.plot(it, [number(r[v]) for r in rows], "o-", ms=3, label=variable_legend(v))
    if all(v.endswith(".x") for v in variables):
        mark_disturbances_1d(ax, config)
    ax.set_xlabel("iteration")
    ax.set_ylabel("location [m]")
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


def contour_levels(z, count=24):
    """Levels that resolve the minimum: log-spaced when J spans more than a decade, else quantiles
    of the finite values (a linear spacing would put one level in the valley around the optimum)."""
    finite = z.compressed() if np.ma.isMaskedArray(z) else z[np.isfinite(z)]
    if finite.size < 2:
        return None
    lo, hi = float(finite.min()), float(finite.max())
    if lo <= 0 or hi <= lo:
        return count
    if hi / lo > 10.0:
        return np.geomspace(lo, hi, count)
    levels = np.unique(np.quantile(finite, np.linspace(0.0, 1.0, count)))
    return levels if levels.size >= 2 else count


def plot_sweep(directory, run_dir):
    rows = read_csv(os.path.join(directory, "sweep.csv"))
    header = list(rows[0].keys())
    variables = design_columns(header, "J")
    with open(os.path.join(directory, "sweep.json")) as f:
        meta = json.load(f)
    config = load_config(directory)
    axes = [a["variable"] for a in meta["axes"]]
    if run_dir is None:
        run_dir = meta.get("run")

    def J(r):
        return number(r["J"]) if r["status"] == "ok" and r["closed_loop_stable"] == "1" else math.nan

    def infeasible(r):
        return "max_violation" in r and number(r["max_violation"]) > 0.0

    if len(axes) == 1:
        v = axes[0]
        fig, ax = plt.subplots(figsize=(6, 4))
        ax.plot([number(r[v]) for r in rows], [J(r) for r in rows], "-", label=J_LABEL)
        if v.endswith(".x"):
            mark_disturbances_1d(ax, config, axis="x")
        ax.set_xlabel(variable_label(v))
        ax.set_ylabel(J_LABEL)
        ax.grid(True, alpha=0.3)
        save(fig, directory, "sweep_line")
        return
    # Two (or the first two of more) swept variables: rows are in row-major order.
    va, vb = axes[0], axes[1]
    na, nb = meta["axes"][0]["count"], meta["axes"][1]["count"]
    stride = len(rows) // (na * nb)  # further axes: draw their first slice
    grid = [[rows[(i * nb + j) * stride] for j in range(nb)] for i in range(na)]
    xs = np.array([[number(r[va]) for r in line] for line in grid])
    ys = np.array([[number(r[vb]) for r in line] for line in grid])
    zs = np.ma.masked_invalid(np.array([[J(r) for r in line] for line in grid]))
    bad = np.array([[infeasible(r) for r in line] for line in grid])
    unstable = np.array([[r["status"] == "ok" and r["closed_loop_stable"] != "1" for r in line] for line in grid])
    path = run_path(run_dir, [va, vb]) if run_dir else None

    fig = plt.figure(figsize=(7, 5.2))
    ax = fig.add_subplot(projection="3d")
    ax.plot_surface(xs, ys, zs, cmap="viridis", linewidth=0, antialiased=True)
    ax.set_xlabel(variable_label(va), labelpad=6)
    ax.set_ylabel(variable_label(vb), labelpad=6)
    ax.set_zlabel("$J$", labelpad=8)  # the full label is the title: a long z label is clipped in 3-D
    ax.set_box_aspect(None, zoom=0.85)
    ax.set_title(J_LABEL + " over the actuator locations")
    save(fig, directory, "sweep_surface")

    fig, ax = plt.subplots(figsize=(6.2, 5))
    levels = contour_levels(zs)
    norm = matplotlib.colors.LogNorm() if isinstance(levels, np.ndarray) and levels[0] > 0 and \
        levels[-1] / levels[0] > 10.0 else None
    cs = ax.contour(xs, ys, zs, levels=levels, cmap="viridis", norm=norm, linewidths=0.8)
    bar = fig.colorbar(cs, ax=ax, label=J_LABEL)
    if isinstance(levels, np.ndarray):
        bar.set_ticks(levels[:: max(1, len(levels) // 8)])
        bar.ax.yaxis.set_major_formatter(matplotlib.ticker.FormatStrFormatter("%.4g"))
        bar.ax.yaxis.set_minor_locator(matplotlib.ticker.NullLocator())
    if bad.any():
        ax.contourf(xs, ys, bad.astype(float), levels=[0.5, 1.5], colors="none", hatches=["////"])
        ax.plot([], [], "s", color="0.6", mfc="none", label="infeasible (constraints)")
    if unstable.any():
        ax.contourf(xs, ys, unstable.astype(float), levels=[0.5, 1.5], colors=["0.85"])
        ax.plot([], [], "s", color="0.85", label="closed loop unstable")
    if "best" in meta:
        ax.plot(meta["best"]["x"][variables.index(va)], meta["best"]["x"][variables.index(vb)], "k*", ms=12,
                label="grid minimum", zorder=5)
    if path:
        ax.plot(path[0], path[1], "r.-", lw=1, ms=3, label="optimizer path")
        ax.plot(path[0][0], path[1][0], "rs", label="start")
    if va.endswith(".x") and vb.endswith(".x"):
        first = True
        for x, y in disturbance_positions(config):
            if y is None:  # a beam: both pairs at the disturbance
                ax.plot([x], [x], "D", mfc="none", mec="tab:orange", mew=1.5, ms=11, zorder=4,
                        label="both pairs at the disturbance" if first else None)
                first = False
    ax.set_xlabel(variable_label(va))
    ax.set_ylabel(variable_label(vb))
    ax.set_aspect("equal", adjustable="box")
    ax.legend(loc="best")
    ax.set_title(J_LABEL + " contours")
    save(fig, directory, "sweep_contour")


# ---------------------------------------------------------------------------------------------
def plot_multistart(directory):
    rows = read_csv(os.path.join(directory, "summary.csv"))
    ok = [r for r in rows if r["status"] == "ok"]
    fig, ax = plt.subplots(figsize=(6, 4))
    ax.bar([int(r["start"]) for r in ok], [number(r["J"]) for r in ok])
    ax.set_xlabel("start")
    ax.set_ylabel("local minimum " + J_LABEL)
    ax.set_title("Multi-start: every local result")
    save(fig, directory, "multistart")


def plot_study(directory):
    rows = read_csv(os.path.join(directory, "study.csv"))
    if not rows:
        return
    config = load_config(directory)
    header = list(rows[0].keys())
    key = header[1]
    variables = [h for h in header[header.index(key) + 1 : header.index("J0")] if not h.startswith("x0_")]
    ok = [r for r in rows if r["status"] == "ok"]
    values = [number(r[key]) for r in ok]
    numeric = all(math.isfinite(v) for v in values)
    if not numeric:  # e.g. inline tables: one position per value, labelled with its text
        values = list(range(1, len(ok) + 1))
    # A log axis when the values span a decade or more (Table 6.6: alpha 0.015..1, C_Ww 0.01..0.8).
    log_axis = numeric and values_span_decades(values) if values else False

    def value_axis(ax):
        ax.set_xlabel(key)
        if log_axis:
            ax.set_xscale("log")
        if not numeric:
            ax.set_xticks(values)
            ax.set_xticklabels([r[key] for r in ok], rotation=30, ha="right", fontsize=7)

    fig, ax = plt.subplots(figsize=(6, 4))
    for v in variables:
        ax.plot(values, [number(r[v]) for r in ok], "o-", label=variable_legend(v))
    if all(v.endswith(".x") for v in variables):
        mark_disturbances_1d(ax, config)
    value_axis(ax)
    ax.set_ylabel("optimal location [m]")
    ax.legend()
    ax.grid(True, which="both", alpha=0.3)
    save(fig, directory, "study_locations")
    fig, ax = plt.subplots(figsize=(6, 4))
    ax.plot(values, [number(r["J0"]) for r in ok], "s--", label="start")
    ax.plot(values, [number(r["J"]) for r in ok], "o-", label="optimum")
    value_axis(ax)
    Js = [number(r[c]) for r in ok for c in ("J0", "J")]
    if Js and all(math.isfinite(J) and J > 0 for J in Js) and max(Js) >= 10 * min(Js):
        ax.set_yscale("log")
    ax.set_ylabel(J_LABEL)
    ax.legend()
    ax.grid(True, which="both", alpha=0.3)
    save(fig, directory, "study_J")


# ---------------------------------------------------------------------------------------------
def plot_simulate(directory):
    rows = read_csv(os.path.join(directory, "impulse.csv"))
    header = list(rows[0].keys())
    config = load_config(os.path.dirname(os.path.abspath(directory))) or load_config(directory)
    placements = sorted({r["placement"] for r in rows}, key=lambda p: (p != "start", p))
    u_unit = control_unit(config) if config else None
    for placement in placements:
        sub = [r for r in rows if r["placement"] == placement]
        t = [number(r["t"]) for r in sub]
        for prefix, name, title, unit in (("z_", "impulse_outputs", "displacement", "m"),
                                          ("u_", "impulse_control", "control effort", u_unit)):
            cols = [h for h in header if h.startswith(prefix) or h.startswith("W" + prefix)]
            if not cols:
                continue
            fig, ax = plt.subplots(figsize=(7, 4))
            for c in cols:
                ax.plot(t, [number(r[c]) for r in sub], lw=0.8, label=output_legend(c))
            ax.set_xlabel("t [s]")
            ax.set_ylabel(f"{title} [{unit}]" if unit else title)
            ax.set_title(f"Impulse response, {title}, {placement} placement")
            ax.legend()
            ax.grid(True, alpha=0.3)
            save(fig, directory, f"{name}_{placement}")
    freq_path = os.path.join(directory, "frequency.csv")
    if os.path.exists(freq_path):
        rows = read_csv(freq_path)
        header = list(rows[0].keys())
        fig, ax = plt.subplots(figsize=(7, 4))
        colors = plt.rcParams["axes.prop_cycle"].by_key()["color"]
        for k, placement in enumerate(placements):
            sub = [r for r in rows if r["placement"] == placement]
            w = [number(r["omega"]) for r in sub]
            for c, style in (("open_loop", ":"), ("closed_loop", "-")):
                if c in header:
                    db = [20.0 * math.log10(v) if v > 0 else math.nan for v in (number(r[c]) for r in sub)]
                    ax.semilogx(w, db, style, color=colors[k % len(colors)], lw=1.0,
                                label=f"{c.replace('_', ' ')}, {placement} placement")
        ax.set_xlabel(r"$\omega$ [rad/s]")
        ax.set_ylabel(r"$\bar\sigma(G_{zd}(j\omega))$ [dB]")
        ax.set_title("Largest singular value, disturbance to weighted errors")
        ax.legend()
        ax.grid(True, which="both", alpha=0.3)
        save(fig, directory, "frequency_response")
        weights = [h for h in header if h.startswith("W_")]
        if weights:
            sub = [r for r in rows if r["placement"] == placements[0]]
            w = [number(r["omega"]) for r in sub]
            fig, ax = plt.subplots(figsize=(7, 4))
            for c in weights:
                db = [20.0 * math.log10(v) if v > 0 else math.nan for v in (number(r[c]) for r in sub)]
                ax.semilogx(w, db, label=weight_legend(c))
            ax.set_xlabel(r"$\omega$ [rad/s]")
            ax.set_ylabel(r"$|W(j\omega)|$ [dB]")
            ax.set_title("Weighting filters")
            ax.legend()
            ax.grid(True, which="both", alpha=0.3)
            save(fig, directory, "weights")


# ---------------------------------------------------------------------------------------------
def plot_compare(directory):
    """J against objective evaluations for every optimizer (first start of each)."""
    with open(os.path.join(directory, "compare.json")) as f:
        runs = json.load(f)
    if isinstance(runs, dict):
        runs = runs.get("runs", [])
    fig, ax = plt.subplots(figsize=(6.5, 4.2))
    drawn = set()
    positive = True
    for run in runs:
        name, run_dir = run.get("optimizer"), run.get("run_dir")
        if not name or not run_dir or name in drawn:
            continue
        if not os.path.isabs(run_dir):
            run_dir = os.path.join(directory, run_dir) if not os.path.exists(run_dir) else run_dir
        path = os.path.join(run_dir, "history.csv")
        if not os.path.exists(path):
            continue
        hist = read_csv(path)
        if not hist or "f_evals" not in hist[0]:
            continue
        Js = [number(r["J"]) for r in hist]
        positive = positive and all(j > 0 for j in Js)
        ax.plot([int(r["f_evals"]) for r in hist], Js, "o-", ms=2.5, lw=1, label=name)
        drawn.add(name)
    if not drawn:
        plt.close(fig)
        return
    if positive:
        ax.set_yscale("log")
    ax.set_xlabel("objective evaluations")
    ax.set_ylabel(J_LABEL)
    ax.set_title("Optimizers compared (first start)")
    ax.legend()
    ax.grid(True, which="both", alpha=0.3)
    save(fig, directory, "compare_J")


def main():
    # Ctrl-C while drawing is an interruption, not an error worth a traceback.
    signal.signal(signal.SIGINT, lambda *_: sys.exit(130))
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("directory")
    parser.add_argument("--run", help="sweep: run directory whose optimizer path is drawn")
    args = parser.parse_args()
    d = args.directory
    drawn = False
    is_compare = os.path.exists(os.path.join(d, "compare.json"))  # its summary.csv is not a multi-start's
    for marker, draw in (("sweep.csv", lambda: plot_sweep(d, args.run)), ("history.csv", lambda: plot_run(d)),
                         ("summary.csv", lambda: None if is_compare else plot_multistart(d)), ("study.csv", lambda: plot_study(d)),
                         ("impulse.csv", lambda: plot_simulate(d)), ("compare.json", lambda: plot_compare(d))):
        if os.path.exists(os.path.join(d, marker)):
            draw()
            drawn = True
    if not drawn:
        sys.exit(f"flexloc_plot: {d} holds no flexloc results")


if __name__ == "__main__":
    try:
        main()
    except KeyboardInterrupt:  # Ctrl-C: an interruption, reported as one by flexloc (exit 128 + SIGINT)
        print("flexloc_plot: interrupted", file=sys.stderr)
        sys.exit(130)
