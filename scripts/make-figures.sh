#!/usr/bin/env bash
# Regenerates docs/figures/ (the Sec. 6.1 beam figures of the thesis) with flexloc commands only.
#
#   scripts/make-figures.sh            # uses build/bin/flexloc (build it first: scripts/build.sh)
#   FLEXLOC=/path/to/flexloc scripts/make-figures.sh
#
# Each command writes its data (CSV/JSON) and its PNG+SVG plots into one directory under
# docs/figures/; only the plots are committed (docs/figures/.gitignore). About a minute on 2 cores.
set -euo pipefail
cd "$(dirname "$0")/.."
FLEXLOC=${FLEXLOC:-build/bin/flexloc}
CASE=configs/thesis/beam_6_1.toml
OUT=docs/figures

# Figs. 6.3-6.4: iterations of the locations and of J from (0.25 L, 0.65 L).
"$FLEXLOC" run "$CASE" -o "$OUT/run"
# Figs. 6.5-6.6: J over both locations (91 x 91 grid), with the optimizer's path.
"$FLEXLOC" sweep "$CASE" --grid x1=0.05:0.95:91 --grid x2=0.05:0.95:91 --run "$OUT/run" -o "$OUT/sweep"
# Figs. 6.9-6.10: optimal J and locations against the coprime controller's alpha.
"$FLEXLOC" study "$CASE" --vary controller.alpha=25,50,75,100,150,200,300 -o "$OUT/study_alpha"
# Figs. 6.13-6.16 (impulse responses at the start and optimal placements) and Fig. 6.17-style
# frequency responses with the weights.
"$FLEXLOC" simulate "$OUT/run" -o "$OUT/simulate"
# Sec. 6.1.3: the bandpass disturbance filter (Fig. 6.17 is the weights plot) moves the optimum to
# (0.25 L, 0.25 L), an antinode of the second mode.
"$FLEXLOC" run configs/thesis/beam_6_1_3_bandpass.toml -o "$OUT/run_bandpass"
"$FLEXLOC" simulate "$OUT/run_bandpass" -o "$OUT/simulate_bandpass"
echo "figures in $OUT/"
