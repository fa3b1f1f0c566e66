#!/usr/bin/env bash
# Every benchmark, one after the other (about 35 minutes on 2 cores). Each prints its
# ratios and peak memory; inputs are synthesised once into bench-out/ and reused.
set -euo pipefail
cd "$(dirname "$0")/.."
for bench in bench_synth.py bench_ingest.py bench_build.py bench_train.py bench_mtp_build.py \
    bench_mtp_train_memory.py; do
    echo "== $bench"
    python "benchmarks/$bench"
done
