#!/usr/bin/env bash
# 10^6 humanoid reaches of 1 s on one GPU (issue 7), timed end to end (planning, simulation,
# scoring, store writes). Run on the device machine after .gpu/install.sh:
#   bash tests/gpu/sweep_1m.sh [WORKERS]   (processes sharing the GPU; each scores its own shards)
#   SHARD=32768 bash tests/gpu/sweep_1m.sh 16   (another shard size: each worker holds one shard
#   on the GPU, 65536 x 16 workers ran out of the H100's 80 GB)
set -uo pipefail
export PYTHONPATH=/tmp/site:$PWD
python3 -m pip install -q --no-deps --no-index --no-build-isolation -e . >/dev/null 2>&1 || true
nvidia-smi --query-gpu=name --format=csv,noheader | tee -a $OUT/gpu.txt
store=/tmp/humanoid_reach_1m.zarr
spec=sweeps/humanoid_reach_1m.toml
if [ -n "${SHARD:-}" ]; then
    sed "s/^shard_size = .*/shard_size = $SHARD/" $spec > /tmp/humanoid_reach_1m.toml
    spec=/tmp/humanoid_reach_1m.toml
fi
rm -rf $store /tmp/warmup.zarr
# compile the kernels first (a 128-instance sweep of the same task), so the timing is the run
python3 -m warp_ep.cli sweep sweeps/humanoid_reach_small.toml --out /tmp/warmup.zarr --device cuda --quiet >/dev/null 2>&1
start=$(date +%s.%N)
python3 -m warp_ep.cli sweep $spec --out $store --device cuda --workers ${1:-1} --quiet 2> $OUT/sweep_err.txt | tail -2
grep "shards timed" $OUT/sweep_err.txt
end=$(date +%s.%N)
echo "sweep wall time (workers ${1:-1}, shard ${SHARD:-65536}): $(python3 -c "print(round($end - $start, 1))") s" | tee -a $OUT/time.txt
tail -3 $OUT/sweep_err.txt
python3 - <<'PY' | tee $OUT/summary.txt
import numpy as np
from warp_ep.sweep import open_sweep
ds = open_sweep("/tmp/humanoid_reach_1m.zarr")
st = ds.status.values
print("instances", st.size, "status counts", dict(zip(*np.unique(st, return_counts=True))))
print("final_error median", float(np.nanmedian(ds.final_error.values)))
PY
