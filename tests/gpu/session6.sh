#!/usr/bin/env bash
# Next GPU session (after .gpu/install.sh): what session 4 left unmeasured, one mode per call.
#   bash tests/gpu/session6.sh tests | long | bench | bench-walk | sweep | sweep-scalar
# tests: every CUDA test (the lane-kernel parity tests were loosened after their first run);
# long: the lane kernel's own rate (131072 x 4000 steps) with the fused tree pass, then the same
#   from .gpu/old (a git archive of the commit before it, carried; its COMMIT file names it);
# bench (humanoid) / bench-walk (humanoid-walk): warp-ep bench, both kernels, 300 and 1000
#   steps, batches 32768 and 65536, with kernel_seconds, against MuJoCo Warp (one call each:
#   MuJoCo Warp's compile and runs take minutes);
# sweep: the 10^6-reach sweep on the lane kernel with the device-side frame outputs
#   (WARP_EP_CUDA_AUTO=simd); sweep-scalar: the same on the scalar kernel, for the ratio.
# If the lane sweep is faster, set warp_ep.simd.AUTO_ON_CUDA = True and say so in
# docs/performance.md. Writes $OUT/*.txt / *.jsonl.
set -uo pipefail
export PYTHONPATH=/tmp/site:$PWD PYTHONUNBUFFERED=1
python3 -m pip install -q --no-deps --no-index --no-build-isolation -e . >/dev/null 2>&1 || true
nvidia-smi --query-gpu=name,clocks.max.sm,memory.total --format=csv,noheader | tee -a $OUT/gpu.txt
case "${1:-tests}" in
tests)
    python3 -m pytest -q -s -m cuda tests/ -p no:cacheprovider 2>&1 | tail -40 | tee $OUT/cuda_tests.txt ;;
long)
    python3 tests/gpu/bench_lanes.py --model humanoid --model humanoid-walk --width 1 \
        --batch 131072 --steps 4000 --repeats 1 2>>$OUT/long_err.txt | tee -a $OUT/long.jsonl
    ln -sfn ../kernels .gpu/old/warp_ep/kernels
    echo "old: $(cat .gpu/old/COMMIT)" | tee -a $OUT/long.jsonl
    (cd .gpu/old && PYTHONPATH=/tmp/site:$PWD python3 tests/gpu/bench_lanes.py --model humanoid \
        --model humanoid-walk --width 1 --batch 131072 --steps 4000 --repeats 1 \
        2>>$OUT/long_err.txt | tee -a $OUT/long.jsonl)
    tail -5 $OUT/long_err.txt ;;
bench|bench-walk)
    model=humanoid; [ "$1" = bench-walk ] && model=humanoid-walk
    for steps in 300 1000; do
        python3 -m warp_ep.cli bench --model $model --batch 32768 --batch 65536 \
            --steps $steps --device cuda --kernel simd --vs-mujoco --repeats 2 \
            2>>$OUT/bench_err.txt | tee -a $OUT/bench.jsonl
        python3 -m warp_ep.cli bench --model $model --batch 32768 --batch 65536 \
            --steps $steps --device cuda --kernel scalar --repeats 2 \
            2>>$OUT/bench_err.txt | tee -a $OUT/bench.jsonl
    done
    tail -5 $OUT/bench_err.txt ;;
sweep)
    WARP_EP_CUDA_AUTO=simd bash tests/gpu/sweep_1m.sh 8 ;;
sweep-scalar)
    WARP_EP_CUDA_AUTO=scalar bash tests/gpu/sweep_1m.sh 8 ;;
esac
