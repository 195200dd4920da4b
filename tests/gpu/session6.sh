#!/usr/bin/env bash
# The next GPU session (after .gpu/install.sh): what sessions 5 and 6 left unmeasured (session 6
# got no machine long enough to run any of it), one mode per call.
#   bash tests/gpu/session6.sh first | second | one | last | ab | ncu | tests | sweep | sweep16 |
#                              sweep-scalar | bench | bench-walk | long | profile
# With ~900 s of device time: `first` then `second`; with ~600 s: `one`; with ~400 s: `last`.
# tests: every CUDA test (the walker lane parity test and the layout test were rewritten after
#   session 5's run; kernel="auto" on CUDA now takes the lane kernel);
# sweep / sweep16: the 10^6-reach sweep with 8 / 16 workers after the host-side changes
#   (outputs=("hand",), the recorder writing no qd or rest lengths, the per-process plan cache);
#   session 5 measured 63.2 s with 8 workers, and 16 x 65536 ran out of GPU memory before the
#   recorder change; sweep-scalar: the same on the scalar kernel;
# bench (humanoid) / bench-walk (humanoid-walk): warp-ep bench, both kernels, 300 and 1000
#   steps, batches 32768 and 65536, with kernel_seconds, against MuJoCo Warp (one call each);
# long: the lane kernel's own rate, 131072 x 4000 steps (session 5: 103.2 M/s humanoid).
# profile: where the whole simulate call's other 0.25 s goes at 65536 x 1000 (80.0 M/s whole
#   call against 114.7 M/s of time-stepping launches, session 5): cProfile of warp-ep bench.
# ncu: Nsight Compute's DRAM, L2 and L1 bytes of one lane-kernel launch (65536 x 200 steps), to
#   set the cost model's counted bytes against what DRAM really moves (skipped without ncu);
# ab: the lane kernel's own rate (131072 x 4000 steps, humanoid and humanoid-walk) at this commit
#   and at the commit in .gpu/old (git archive, carried; session 6: 9cf8f80, before the chain-link
#   register hand-over), the old one first, then HEAD, in one call;
# first: tests, sweep and the MuJoCo Warp ratio (65536 x 1000) in one call (timeouts keep it
#   under the 600 s a call may run; what finished is in $OUT either way);
# last: the humanoid's long rate, the lane kernel's CUDA tests, the MuJoCo Warp ratio (~400 s);
# one: long (new kernel only), tests, the MuJoCo Warp ratio and the sweep, for a session with
#   one call's device time left;
# second: ab, the memory-pool probe and ncu in one call.
# Writes $OUT/*.txt / *.jsonl.
set -uo pipefail
export PYTHONPATH=/tmp/site:$PWD PYTHONUNBUFFERED=1
python3 -m pip install -q --no-deps --no-index --no-build-isolation -e . >/dev/null 2>&1 || true
nvidia-smi --query-gpu=name,clocks.max.sm,memory.total --format=csv,noheader | tee -a $OUT/gpu.txt
case "${1:-tests}" in
last)
    timeout 140 python3 tests/gpu/bench_lanes.py --model humanoid --width 1 --batch 131072 \
        --steps 4000 --repeats 1 --no-scalar 2>>$OUT/long_err.txt | tee -a $OUT/long.jsonl
    timeout 150 python3 -m pytest -q -s -m cuda tests/test_cuda.py -k "lane or outputs or layouts" \
        -p no:cacheprovider 2>&1 | tail -30 > $OUT/cuda_tests.txt; tail -3 $OUT/cuda_tests.txt
    timeout 100 python3 -m warp_ep.cli bench --model humanoid --batch 65536 --steps 1000 \
        --device cuda --kernel simd --vs-mujoco --repeats 2 2>>$OUT/bench_err.txt \
        | tee -a $OUT/bench.jsonl ;;
one)
    timeout 130 python3 tests/gpu/bench_lanes.py --model humanoid --model humanoid-walk --width 1 \
        --batch 131072 --steps 4000 --repeats 1 --no-scalar 2>>$OUT/long_err.txt | tee -a $OUT/long.jsonl
    timeout 170 python3 -m pytest -q -s -m cuda tests/ -p no:cacheprovider 2>&1 | tail -40 \
        > $OUT/cuda_tests.txt; tail -3 $OUT/cuda_tests.txt
    timeout 100 python3 -m warp_ep.cli bench --model humanoid --batch 65536 --steps 1000 \
        --device cuda --kernel simd --vs-mujoco --repeats 2 2>>$OUT/bench_err.txt \
        | tee -a $OUT/bench.jsonl
    timeout 110 bash tests/gpu/sweep_1m.sh 8 ;;
first)
    timeout 235 python3 -m pytest -q -s -m cuda tests/ -p no:cacheprovider 2>&1 | tail -40 \
        > $OUT/cuda_tests.txt; tail -3 $OUT/cuda_tests.txt
    timeout 150 bash tests/gpu/sweep_1m.sh 8
    timeout 45 python3 tests/perf/reach_shard_profile.py 65536 30 cuda 2>&1 | grep -v "^Warp\|^Module" \
        > $OUT/shard_profile.txt
    timeout 130 python3 -m warp_ep.cli bench --model humanoid --batch 65536 --steps 1000 \
        --device cuda --kernel simd --vs-mujoco --repeats 2 2>>$OUT/bench_err.txt \
        | tee -a $OUT/bench.jsonl ;;
second)
    bash tests/gpu/session6.sh ab
    timeout 60 python3 tests/gpu/mempool_probe.py 2>>$OUT/bench_err.txt | tee $OUT/mempool.jsonl
    NCU_TIMEOUT=120 bash tests/gpu/session6.sh ncu ;;
tests)
    python3 -m pytest -q -s -m cuda tests/ -p no:cacheprovider 2>&1 | tail -40 | tee $OUT/cuda_tests.txt ;;
long)
    python3 tests/gpu/bench_lanes.py --model humanoid --model humanoid-walk --width 1 \
        --batch 131072 --steps 4000 --repeats 1 2>>$OUT/long_err.txt | tee -a $OUT/long.jsonl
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
profile)
    python3 -m cProfile -s tottime -m warp_ep.cli bench --model humanoid --batch 65536 \
        --steps 1000 --device cuda --kernel simd --repeats 3 2>&1 | head -60 | tee $OUT/profile.txt ;;
ncu)
    ncu_bin=$(command -v ncu || ls /usr/local/cuda*/bin/ncu /opt/nvidia/nsight-compute/*/ncu 2>/dev/null | head -1)
    echo "ncu: ${ncu_bin:-none}" | tee $OUT/ncu.txt
    [ -n "$ncu_bin" ] && timeout ${NCU_TIMEOUT:-240} $ncu_bin --target-processes all -k regex:simulate -c 8 \
        --metrics dram__bytes_read.sum,dram__bytes_write.sum,lts__t_bytes.sum,l1tex__t_bytes.sum,gpu__time_duration.sum,sm__warps_active.avg.pct_of_peak_sustained_active,dram__throughput.avg.pct_of_peak_sustained_elapsed,launch__registers_per_thread \
        python3 tests/gpu/bench_lanes.py --model humanoid --width 1 --batch 65536 --steps 200 \
        --repeats 1 2>&1 | tail -60 | tee -a $OUT/ncu.txt ;;
ab)
    ln -sfn ../kernels .gpu/old/warp_ep/kernels
    echo "old: $(cat .gpu/old/COMMIT)" | tee -a $OUT/ab.jsonl
    (cd .gpu/old && PYTHONPATH=/tmp/site:$PWD timeout 280 python3 tests/gpu/bench_lanes.py \
        --model humanoid --model humanoid-walk --width 1 --batch 131072 --steps 4000 \
        --repeats 1 --no-scalar 2>>$OUT/ab_err.txt | tee -a $OUT/ab.jsonl)
    echo "new: $(git rev-parse --short HEAD)" | tee -a $OUT/ab.jsonl
    timeout 280 python3 tests/gpu/bench_lanes.py --model humanoid --model humanoid-walk --width 1 \
        --batch 131072 --steps 4000 --repeats 1 --no-scalar 2>>$OUT/ab_err.txt | tee -a $OUT/ab.jsonl
    tail -5 $OUT/ab_err.txt ;;
sweep)
    bash tests/gpu/sweep_1m.sh 8 ;;
sweep16)
    bash tests/gpu/sweep_1m.sh 16 ;;
esac
