#!/usr/bin/env bash
# Reruns the paper's experiments (CVPR 2017 Fig. 3, 4, 6; supplementary Fig. 3 to 6) with
# `certreg eval`, writes the CSVs and summaries to OUT (default build/eval) and draws the
# figures into docs/figures and the tables into OUT/tables.md. Usage: scripts/reproduce_paper.sh [OUT] (after a build in build/).
set -euo pipefail
cd "$(dirname "$0")/.."
out=${1:-build/eval}
trials=${TRIALS:-100}
certreg=build/apps/certreg
methods=strengthened,olsson,local,local-identity
shared=../shared/data/space_station.txt
mkdir -p "$out" docs/figures

run() {
  local label=$1
  shift
  echo "== $label"
  "$certreg" eval "$@" --trials "$trials" --methods "$methods" --label "$label" \
    --csv "$out/$label.csv" | tee "$out/$label.txt"
}

# Supplementary Fig. 3: m_hat 7 to 15 at sigma 0.1, 0.5 and 1.
run mhat_sweep synthetic --mhat 7:15 --sigma 0.1,0.5,1
# Paper Fig. 3 (m_hat 10) and supplementary Fig. 4: sigma 0 to 0.5 at m_hat 7, 10, 14, 21.
run sigma_sweep synthetic --mhat 7,10,14,21 --sigma 0:0.5:0.05
# Paper Fig. 4 and supplementary Fig. 5: sigma 1 to 1000 at m_hat 7.
run severe_noise synthetic --mhat 7 --sigma 1,2,5,10,20,50,100,200,500,1000
# Paper Fig. 6 and supplementary Fig. 6: Space Station subsets, m_hat 7 to 15.
if [[ -f "$shared" ]]; then
  run space_station_subsets subsets "$shared" --mhat 7:15
else
  echo "skipping the Space Station subsets: $shared not found" >&2
fi

"${PYTHON:-/usr/bin/python3}" scripts/plot_eval.py "$out"/*.csv --out docs/figures \
  --markdown "$out/tables.md"
