#!/usr/bin/env bash
# The CS-LSTM protocol table of docs/cslstm-experiment.md, from nothing: six synthetic
# recordings (three US-101, three I-80), one `--preset cslstm` build, every model trained
# two at a time on one thread each, then one `ngsim evaluate` over every run (test split).
#
#   benchmarks/cslstm_table.sh [OUT]        (default OUT: bench-out/cslstm-table)
#
# Every model trains with this project's recipe (`--recipe default`: standardised, offset
# from constant velocity, one-cycle; the CS-LSTM variants on their likelihood), and
# CS-LSTM(M) once more with the release's schedule (`--recipe released`).
# Sizes (environment): MINUTES per recording (default 0.5: 89,887 training samples), EPOCHS
# of every run (default 2; the released schedule keeps its share: 1 of MSE, 1 of NLL), SEEDS
# of CS-LSTM(M) and GR (default "0 1 2"), JOBS at once (default 2). docs/cslstm-experiment.md
# says why these sizes. Each run's log is in OUT/logs/; a finished run folder is resumed
# (so left as it is), not retrained.
set -euo pipefail
cd "$(dirname "$0")/.."
OUT=${1:-bench-out/cslstm-table}
MINUTES=${MINUTES:-0.5}
EPOCHS=${EPOCHS:-2}
SEEDS=${SEEDS:-"0 1 2"}
JOBS=${JOBS:-2}
export OMP_NUM_THREADS=1 MKL_NUM_THREADS=1
mkdir -p "$OUT/raw" "$OUT/runs" "$OUT/logs"
start=$(date +%s)

# the six recordings of the protocol, each with its own seed
i=0
for name in us-101:0750am-0805am us-101:0805am-0820am us-101:0820am-0835am \
    i-80:0400-0415 i-80:0500-0515 i-80:0515-0530; do
    i=$((i + 1))
    file="$OUT/raw/trajectories-${name#*:}.txt"
    [ -f "$file" ] || ngsim synth --out "$file" --location "${name%%:*}" --minutes "$MINUTES" \
        --seed "$i" > /dev/null
done
[ -f "$OUT/build/manifest.json" ] || ngsim build "$OUT/raw" --preset cslstm --out "$OUT/build" --quiet
echo "build: $(( $(date +%s) - start )) s"

# model/seed/recipe: one seed of every model first (a whole table early), then the other
# seeds of CS-LSTM(M) and GR, then CS-LSTM(M) on the release's own schedule
pairs="cslstm-m/0/default gr/0/default cslstm/0/default vlstm/0/default g/0/default r/0/default"
for seed in $SEEDS; do
    [ "$seed" = 0 ] || pairs="$pairs cslstm-m/$seed/default gr/$seed/default"
done
pairs="$pairs cslstm-m/0/released"
name_of() { local IFS=/; set -- $1; echo "$1-$3-s$2"; }

# shellcheck disable=SC2016
echo $pairs | tr ' ' '\n' | xargs -P "$JOBS" -I{} sh -c '
    model=$(echo "$1" | cut -d/ -f1); seed=$(echo "$1" | cut -d/ -f2)
    recipe=$(echo "$1" | cut -d/ -f3); name="$model-$recipe-s$seed"
    t0=$(date +%s)
    ngsim train "$2/build" --out "$2/runs/$name" --model "$model" --seed "$seed" \
        --recipe "$recipe" --epochs "$3" --threads 1 > "$2/logs/$name.log" 2>&1
    echo "$name: $(( $(date +%s) - t0 )) s"
' _ {} "$OUT" "$EPOCHS"
echo "training: $(( $(date +%s) - start )) s since the start"

runs=""
for p in $pairs; do runs="$runs $OUT/runs/$(name_of "$p")"; done
# shellcheck disable=SC2086
ngsim evaluate $runs --split test --json > "$OUT/table.json"
# shellcheck disable=SC2086
COLUMNS=160 ngsim evaluate $runs --split test > "$OUT/table.txt"
python benchmarks/cslstm_table.py "$OUT/table.json" > "$OUT/table.md"
cat "$OUT/table.md"
echo "all: $(( $(date +%s) - start )) s"
