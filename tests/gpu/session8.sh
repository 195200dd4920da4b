#!/usr/bin/env bash
# The next GPU session's calls (after .gpu/install.sh), the most wanted first, so that a machine
# taken back mid-call still leaves the first answers in $OUT. Session 7 found the one-lane
# kernel bound by occupancy, not DRAM (docs/performance.md, "Session 7"); this times the
# register caps and block sizes that let more warps share an SM, and finds the whole call's
# fixed cost.
#   bash tests/gpu/session8.sh first   (~500 s) where the whole call's 0.23 s goes
#        (tests/gpu/fixed_cost.py), Nsight Compute's stall reasons of the lane kernel, then the lane kernel's own rate (humanoid and walker,
#        131072 x 4000) at register cap / block size 128/256 (the default), 0/256, 80/256,
#        64/256 and 96/128 (~25 s each with the carried cubins), then the MuJoCo Warp ratio
#        at the defaults (MuJoCo Warp compiles its kernels cold: ~90 s);
#   bash tests/gpu/session8.sh second [CAP]   (~450 s) at the best of them (no CAP: the
#        defaults per kind of model): the MuJoCo Warp ratio (65536 x 1000, same process), every
#        CUDA test, the 10^6-reach sweep.
# (WARP_EP_CUDA_MAX_REGISTERS sets the cap of both the fixed-base and the contact models' time
# steps; without it they are 128 and none.)
# The cubins of every variant are compiled here ahead of time, carried in .gpu/cache:
#   python tests/gpu/aot_compile.py .gpu/cache --scalar      (the defaults, incl. _contacts)
#   WARP_EP_CUDA_MAX_REGISTERS=0|80|64 python tests/gpu/aot_compile.py .gpu/cache
#   WARP_EP_CUDA_MAX_REGISTERS=96 python tests/gpu/aot_compile.py .gpu/cache --block-dim 128
# (the same commands with --check say whether .gpu/cache still holds them: after any change
# under kernels/ the hashes change and they must be compiled again, before the GPU session)
# WARP_EP_WARP_VERBOSE=1 shows Warp's module loads: "(cached)" means the carried cubin was used.
# At most 8 files come back from $OUT: log.txt, bench.jsonl, err.txt, and sweep_1m.sh's gpu.txt,
# time.txt, summary.txt, sweep_err.txt.
set -uo pipefail
export PYTHONPATH=/tmp/site:$PWD PYTHONUNBUFFERED=1 WARP_EP_WARP_VERBOSE=1
python3 -m pip install -q --no-deps --no-index --no-build-isolation -e . >/dev/null 2>&1 || true
log=$OUT/log.txt
step() { echo "== $(date +%T) $*" | tee -a $log; }
if [ -d .gpu/cache/1.19.0 ]; then mkdir -p ~/.cache/warp && cp -r --update=none .gpu/cache/1.19.0 ~/.cache/warp/; fi
case "${1:-first}" in
first)
    nvidia-smi --query-gpu=name,clocks.max.sm,memory.total --format=csv,noheader | tee -a $log
    step "the whole call's stages, humanoid 65536 x 1000"
    timeout 60 python3 tests/gpu/fixed_cost.py --model humanoid --batch 65536 --steps 1000 \
        2>>$OUT/err.txt | tee -a $log
    step "Nsight Compute: why the warps stall (lane kernel, cap 128, 65536 x 200)"
    ncu_bin=$(command -v ncu || ls /usr/local/cuda*/bin/ncu 2>/dev/null | head -1)
    [ -n "$ncu_bin" ] && timeout 90 $ncu_bin --target-processes all -k regex:simulate -c 1 \
        --section WarpStateStats --section SchedulerStats --section Occupancy \
        --section LaunchStats --section MemoryWorkloadAnalysis --section ComputeWorkloadAnalysis \
        python3 tests/gpu/bench_lanes.py --model humanoid --width 1 --batch 65536 --steps 200 \
        --repeats 1 --no-scalar 2>&1 | grep -v "^Module" | tail -150 >> $log
    for variant in 128:256 0:256 80:256 64:256 96:128; do
        cap=${variant%:*}; block=${variant#*:}
        step "register cap $cap, block $block: lane kernel's own rate, 131072 x 4000"
        WARP_EP_CUDA_MAX_REGISTERS=$cap timeout 75 python3 tests/gpu/bench_lanes.py --model humanoid \
            --model humanoid-walk --width 1 --batch 131072 --steps 4000 --repeats 1 --no-scalar \
            --block-dim $block 2>>$OUT/err.txt | grep -v "^Module" \
            | sed "s/^{/{\"register_cap\": $cap, \"block_dim\": $block, /" | tee -a $OUT/bench.jsonl
    done
    step "defaults per kind of model: bench vs MuJoCo Warp, humanoid 65536 x 1000"
    timeout 220 python3 -m warp_ep.cli bench --model humanoid --batch 65536 --steps 1000 \
        --device cuda --kernel simd --vs-mujoco --repeats 2 2>>$OUT/err.txt | grep -v "^Module" \
        | sed 's/^{/{"register_cap": "default", /' | tee -a $OUT/bench.jsonl
    grep -c "(compiled)" $log $OUT/err.txt ;;
second)
    # no CAP: the defaults per kind of model (kernels/simd_step.py: 128 without contacts, none
    # with); a CAP sets WARP_EP_CUDA_MAX_REGISTERS for both
    cap=${2:-}; block=${3:-256}
    [ -n "$cap" ] && export WARP_EP_CUDA_MAX_REGISTERS=$cap
    [ "$block" = 256 ] || echo "note: warp-ep bench and the sweep launch with Warp's 256 threads per block" | tee -a $log
    step "register cap $cap: bench vs MuJoCo Warp, humanoid 65536 x 1000"
    timeout 220 python3 -m warp_ep.cli bench --model humanoid \
        --batch 65536 --steps 1000 --device cuda --kernel simd --vs-mujoco --repeats 2 \
        2>>$OUT/err.txt | grep -v "^Module" | sed "s/^{/{\"register_cap\": \"${cap:-default}\", /" | tee -a $OUT/bench.jsonl
    step "CUDA tests (register cap $cap)"
    timeout 130 python3 -m pytest -o addopts="" -q -m cuda tests/ \
        -p no:cacheprovider 2>&1 | grep -v "^Module" | tail -30 >> $log
    step "sweep 10^6 reaches, 8 workers (register cap $cap)"
    WARP_EP_WARP_VERBOSE=0 WARP_EP_CUDA_AUTO=simd timeout 100 \
        bash tests/gpu/sweep_1m.sh 8 2>&1 | tee -a $log ;;
esac
