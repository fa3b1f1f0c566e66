#!/usr/bin/env bash
# Every benchmark, one after the other (about 35 minutes on 2 cores). Each prints its
# ratios and peak memory; inputs are synthesised once into bench-out/ and reused. The
# speed goals of all of them are printed side by side at the end (benchmarks/_goals.py).
set -euo pipefail
cd "$(dirname "$0")/.."
rm -rf bench-out/goals
for bench in bench_synth.py bench_ingest.py bench_build.py bench_train.py bench_mtp_build.py \
    bench_mtp_train_memory.py bench_cslstm.py; do
    echo "== $bench"
    python "benchmarks/$bench"
done
echo "== goal table"
python benchmarks/goal_table.py
