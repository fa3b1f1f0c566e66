#!/usr/bin/env bash
# The CS-LSTM protocol table of docs/cslstm-experiment.md, from nothing: six synthetic
# recordings (three US-101, three I-80), one `--preset cslstm` build, every model trained
# two at a time on one thread each, then one `ngsim evaluate` over every run (test split).
#
#   benchmarks/cslstm_table.sh [OUT]        (default OUT: bench-out/cslstm-table)
#
# Sizes (environment): MINUTES per recording (default 0.2: 29,000 training samples), EPOCHS
# of every model (default 4: the released schedule's share, 2 of MSE then 2 of NLL for the
# CS-LSTM variants; 8 is the release's own), SEEDS of CS-LSTM(M) and GR (default "0 1 2"),
# JOBS at once (default 2). docs/cslstm-experiment.md says why these sizes. Each run's log
# is in OUT/logs/; a run folder already trained is resumed (so finished), not retrained.
set -euo pipefail
cd "$(dirname "$0")/.."
OUT=${1:-bench-out/cslstm-table}
MINUTES=${MINUTES:-0.2}
EPOCHS=${EPOCHS:-4}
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

# model:seed pairs, longest first so the two slots finish together
pairs=""
for seed in $SEEDS; do pairs="$pairs cslstm-m:$seed"; done
pairs="$pairs cslstm:0 vlstm:0"
for seed in $SEEDS; do pairs="$pairs gr:$seed"; done
pairs="$pairs g:0 r:0"
echo $pairs | tr ' ' '\n' | xargs -P "$JOBS" -I{} sh -c '
    model=${1%%:*}; seed=${1#*:}
    run="$2/runs/$model-s$seed"
    t0=$(date +%s)
    ngsim train "$2/build" --out "$run" --model "$model" --seed "$seed" --epochs "$3" \
        --threads 1 > "$2/logs/$model-s$seed.log" 2>&1
    echo "$model seed $seed: $(( $(date +%s) - t0 )) s"
' _ {} "$OUT" "$EPOCHS"
echo "training: $(( $(date +%s) - start )) s since the start"

runs=$(for p in $pairs; do echo "$OUT/runs/${p%%:*}-s${p#*:}"; done)
# shellcheck disable=SC2086
ngsim evaluate $runs --split test --json > "$OUT/table.json"
# shellcheck disable=SC2086
COLUMNS=160 ngsim evaluate $runs --split test > "$OUT/table.txt"
python benchmarks/cslstm_table.py "$OUT/table.json" > "$OUT/table.md"
cat "$OUT/table.md"
echo "all: $(( $(date +%s) - start )) s"
