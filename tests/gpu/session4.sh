#!/usr/bin/env bash
# Session 3 (2026-12-13) final GPU check of main (after .gpu/install.sh): every CUDA test, then
# the thread-per-instance humanoid benchmarks against MuJoCo Warp in the same process.
#   bash tests/gpu/session4.sh
# Writes $OUT/gpu.txt, $OUT/cuda_tests.txt, $OUT/bench.jsonl (stderr: $OUT/bench_err.txt).
set -uo pipefail
export PYTHONPATH=/tmp/site:$PWD PYTHONUNBUFFERED=1
python3 -m pip install -q --no-deps --no-index --no-build-isolation -e . >/dev/null 2>&1 || true
nvidia-smi --query-gpu=name,clocks.max.sm,memory.total --format=csv,noheader | tee -a $OUT/gpu.txt
python3 -m pytest -q -m cuda tests/ -p no:cacheprovider 2>&1 | tail -15 | tee $OUT/cuda_tests.txt
for model in humanoid humanoid-walk; do
    python3 -m warp_ep.cli bench --model $model --batch 32768 --steps 300 --device cuda \
        --vs-mujoco --json 2>>$OUT/bench_err.txt | tee -a $OUT/bench.jsonl
done
tail -5 $OUT/bench_err.txt
