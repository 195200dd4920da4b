#!/usr/bin/env bash
# 10^6 humanoid reaches of 1 s on one GPU (sweeps/humanoid_reach_1m.toml), timed end to end:
# planning, simulation, scoring and store writes, after a 128-instance warm-up sweep of the
# same task that compiles (or loads) the kernels.
#   bash benchmarks/sweep_1m.sh [WORKERS]        worker processes sharing the GPU (default: the
#                                                spec's [run] workers, 8); each scores its shards
#   SHARD=32768 bash benchmarks/sweep_1m.sh 16   another shard size (each worker holds one shard
#                                                on the GPU: 16 x 65536 needs more than 80 GB)
#   DEVICE=cpu SPEC=sweeps/humanoid_reach_small.toml bash benchmarks/sweep_1m.sh 1
#                                                the same script as a CPU smoke run
# Writes the store, the sweep's log, the wall time and the outcome counts under OUT (default
# outputs/sweep_1m); PYTHON (default python3) must have warp-ep installed.
set -uo pipefail
PYTHON=${PYTHON:-python3}
DEVICE=${DEVICE:-cuda}
spec=${SPEC:-sweeps/humanoid_reach_1m.toml}
OUT=${OUT:-outputs/sweep_1m}
mkdir -p "$OUT"
store=$OUT/store.zarr
command -v nvidia-smi >/dev/null && nvidia-smi --query-gpu=name --format=csv,noheader | tee "$OUT/gpu.txt"
if [ -n "${SHARD:-}" ]; then
    sed "s/^shard_size = .*/shard_size = $SHARD/" "$spec" > "$OUT/spec.toml"
    spec=$OUT/spec.toml
fi
workers=()
[ -n "${1:-}" ] && workers=(--workers "$1")
rm -rf "$store" "$OUT/warmup.zarr"
$PYTHON -m warp_ep.cli sweep sweeps/humanoid_reach_small.toml --out "$OUT/warmup.zarr" \
    --device "$DEVICE" --quiet >/dev/null 2>&1
start=$(date +%s.%N)
$PYTHON -m warp_ep.cli sweep "$spec" --out "$store" --device "$DEVICE" "${workers[@]}" --quiet \
    2> "$OUT/sweep_err.txt" | tail -2
end=$(date +%s.%N)
grep "shards timed" "$OUT/sweep_err.txt"
echo "sweep wall time (workers ${1:-spec}, shard ${SHARD:-spec}): $($PYTHON -c "print(round($end - $start, 1))") s" \
    | tee "$OUT/time.txt"
STORE=$store $PYTHON - <<'PY' | tee "$OUT/summary.txt"
import os

import numpy as np

from warp_ep.sweep import open_sweep

ds = open_sweep(os.environ["STORE"])
st = ds.status.values
print("instances", st.size, "status counts", dict(zip(*np.unique(st, return_counts=True))))
print("final_error median", float(np.nanmedian(ds.final_error.values)))
PY
