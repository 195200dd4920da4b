#!/usr/bin/env bash
# Session 4 (2026-12-13) GPU run (after .gpu/install.sh): the lane kernel on CUDA against the
# scalar kernel (registers, block sizes, widths), then every CUDA test and MuJoCo Warp.
#   bash tests/gpu/session5.sh lanes | tests
# Writes $OUT/gpu.txt, $OUT/lanes.jsonl, $OUT/cuda_tests.txt, $OUT/bench.jsonl (stderr: *_err.txt).
set -uo pipefail
export PYTHONPATH=/tmp/site:$PWD PYTHONUNBUFFERED=1
python3 -m pip install -q --no-deps --no-index --no-build-isolation -e . >/dev/null 2>&1 || true
nvidia-smi --query-gpu=name,clocks.max.sm,memory.total --format=csv,noheader | tee -a $OUT/gpu.txt
case "${1:-lanes}" in
lanes)
    python3 tests/gpu/bench_lanes.py --width 1 --width 2 --batch 8192 --batch 32768 \
        --batch 131072 --block-dim 64 --block-dim 256 2>>$OUT/lanes_err.txt | tee -a $OUT/lanes.jsonl
    tail -5 $OUT/lanes_err.txt ;;
tests)
    python3 -m pytest -q -s -m cuda tests/ -p no:cacheprovider 2>&1 | tail -25 | tee $OUT/cuda_tests.txt
    for model in humanoid humanoid-walk; do
        python3 -m warp_ep.cli bench --model $model --batch 32768 --steps 300 --device cuda \
            --vs-mujoco --json 2>>$OUT/bench_err.txt | tee -a $OUT/bench.jsonl
        python3 -m warp_ep.cli bench --model $model --batch 32768 --steps 300 --device cuda \
            --kernel simd --json 2>>$OUT/bench_err.txt | tee -a $OUT/bench.jsonl
    done
    tail -5 $OUT/bench_err.txt ;;
esac
