#!/usr/bin/env bash
# GPU session script. Run on the device machine from the repo root after .gpu/install.sh:
#   bash tests/gpu/session2.sh tests    # CUDA tests + instance- vs body-major layouts
#   bash tests/gpu/session2.sh mujoco   # warp_ep vs MuJoCo Warp on the same exported models
set -uo pipefail
export PYTHONPATH=/tmp/site:$PWD
python3 -m pip install -q --no-deps --no-index --no-build-isolation -e . >/dev/null 2>&1 || true
nvidia-smi --query-gpu=name,memory.total,driver_version --format=csv,noheader | tee -a $OUT/gpu.txt
if [ "${1:-tests}" = tests ]; then
  python3 -m pytest -q -m cuda tests/test_cuda.py -p no:cacheprovider 2>&1 | tail -15 | tee $OUT/cuda_tests.txt
  python3 tests/gpu/bench_layout.py --steps 200 --repeats 3 2>>$OUT/bench_err.txt | tee -a $OUT/layout.jsonl
else
  for model in humanoid humanoid-walk arm3; do
    python3 -m warp_ep.cli bench --model $model --batch 8192 --batch 32768 --steps 300 \
      --device cuda --vs-mujoco --repeats 3 2>>$OUT/bench_err.txt | tee -a $OUT/bench.jsonl
  done
fi
tail -5 $OUT/bench_err.txt 2>/dev/null
