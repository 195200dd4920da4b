#!/usr/bin/env bash
# Session 4 (2026-12-13) GPU runs (after .gpu/install.sh): the lane kernel on CUDA against the
# scalar kernel, every CUDA test, MuJoCo Warp, the 10^6-reach sweep. One mode per device call:
#   bash tests/gpu/session5.sh lanes | old | tests | mujoco | sweep
# lanes: tests/gpu/bench_lanes.py (widths 1 and 2, blocks of 64 and 256 threads, registers);
# old: the same bench from a copy of an earlier commit in .gpu/old (git archive, carried);
# tests: pytest -m cuda; mujoco: warp-ep bench --vs-mujoco with both kernels at 32768;
# sweep: tests/gpu/sweep_1m.sh with the lane kernel (the default on CUDA), 8 workers.
# Writes $OUT/gpu.txt and one .jsonl / .txt per mode (stderr: $OUT/*_err.txt).
set -uo pipefail
export PYTHONPATH=/tmp/site:$PWD PYTHONUNBUFFERED=1
python3 -m pip install -q --no-deps --no-index --no-build-isolation -e . >/dev/null 2>&1 || true
nvidia-smi --query-gpu=name,clocks.max.sm,memory.total --format=csv,noheader | tee -a $OUT/gpu.txt
case "${1:-lanes}" in
lanes)
    python3 tests/gpu/bench_lanes.py --width 1 --width 2 --batch 8192 --batch 32768 \
        --batch 131072 --block-dim 64 --block-dim 256 2>>$OUT/lanes_err.txt | tee -a $OUT/lanes.jsonl
    tail -5 $OUT/lanes_err.txt ;;
old)
    ln -sfn ../kernels .gpu/old/warp_ep/kernels
    (cd .gpu/old && PYTHONPATH=/tmp/site:$PWD python3 tests/gpu/bench_lanes.py --width 1 \
        --batch 8192 --batch 32768 --batch 131072 2>>$OUT/old_err.txt | tee -a $OUT/old.jsonl)
    tail -5 $OUT/old_err.txt ;;
tests)
    python3 -m pytest -q -s -m cuda tests/ -p no:cacheprovider 2>&1 | tail -30 | tee $OUT/cuda_tests.txt ;;
mujoco)
    for model in humanoid humanoid-walk; do
        python3 -m warp_ep.cli bench --model $model --batch 32768 --steps 300 --device cuda \
            --vs-mujoco --json 2>>$OUT/bench_err.txt | tee -a $OUT/bench.jsonl
        python3 -m warp_ep.cli bench --model $model --batch 32768 --steps 300 --device cuda \
            --kernel simd --json 2>>$OUT/bench_err.txt | tee -a $OUT/bench.jsonl
    done
    tail -5 $OUT/bench_err.txt ;;
sweep)
    bash tests/gpu/sweep_1m.sh 8 ;;
esac
