#!/usr/bin/python3
"""Overlays the J histories of several `flexloc run` directories in one figure (PNG + SVG).

    compare_histories.py OUT_NAME OUT_DIR LABEL=RUN_DIR [LABEL=RUN_DIR ...] [--title T] [--log]

Used for docs/controller_comparison.md (Figs. 6.39-6.43: one structure, several controllers).
Reads each RUN_DIR/history.csv with flexloc_plot's helpers.
"""
import argparse
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import flexloc_plot as fp  # noqa: E402


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("name")
    parser.add_argument("out_dir")
    parser.add_argument("runs", nargs="+", help="LABEL=RUN_DIR")
    parser.add_argument("--title", default="Objective histories")
    parser.add_argument("--log", action="store_true", help="logarithmic J axis")
    args = parser.parse_args()
    fig, ax = fp.plt.subplots(figsize=(6.5, 4.2))
    for spec in args.runs:
        label, _, run_dir = spec.partition("=")
        rows = fp.read_csv(os.path.join(run_dir, "history.csv"))
        if not rows:
            sys.exit(f"compare_histories: {run_dir}/history.csv is empty")
        ax.plot([int(r["iteration"]) for r in rows], [fp.number(r["J"]) for r in rows], "o-", ms=3, label=label)
    if args.log:
        ax.set_yscale("log")
    ax.set_xlabel("iteration")
    ax.set_ylabel(r"$J = \mathcal{H}_2^2$")
    ax.set_title(args.title)
    ax.legend()
    ax.grid(True, alpha=0.3)
    os.makedirs(args.out_dir, exist_ok=True)
    fp.save(fig, args.out_dir, args.name)


if __name__ == "__main__":
    main()
