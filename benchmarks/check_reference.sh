#!/usr/bin/env bash
# Prove that a speed change changed nothing: build the two reference inputs with the
# checked-out code and compare them, file by file and relation by relation, with builds
# made before the change (benchmarks/compare_builds.py).
#
#   bash benchmarks/check_reference.sh make   # once, on the commit before the change
#   bash benchmarks/check_reference.sh        # after every step
#
# STP: a 15-minute synthetic US-101 recording; MTP: a 4-minute one (bench-out/build/).
set -euo pipefail
cd "$(dirname "$0")/.."
where=bench-out/after
if [[ "${1:-}" == make ]]; then where=bench-out/reference; fi
(cd benchmarks && python -c "
from pathlib import Path
from bench_build import make_inputs
make_inputs(Path('../bench-out/build'), 15.0, 1)
make_inputs(Path('../bench-out/build'), 4.0, 1)
")
rm -rf "$where/stp" "$where/mtp"
mkdir -p "$where"
ngsim build bench-out/build/raw-15min/trajectories-0750am-0805am.csv --out "$where/stp" --quiet
ngsim build bench-out/build/raw-4min/trajectories-0750am-0805am.csv --task mtp \
    --out "$where/mtp" --quiet
if [[ "$where" == bench-out/after ]]; then
    python benchmarks/compare_builds.py bench-out/reference/stp "$where/stp"
    python benchmarks/compare_builds.py bench-out/reference/mtp "$where/mtp"
fi
