#!/usr/bin/env bash
# GPU calls of session 9 (after .gpu/install.sh): the link-frame ABA (kernels/simd_link.py),
# which the fixed-base humanoid now takes at one lane per thread, timed against the
# world-frame kernel it replaces, in one call, the most wanted first (a machine taken back
# mid-call still leaves the first answers in $OUT).
#   bash tests/gpu/session9.sh first   (~400 s) the lane kernels' own rates, 131072 x 4000
#        steps: humanoid (link frame, cap 128) and walker (world frame; no cap until the
#        fourth call, 128 since) at the defaults; the humanoid on the world-frame kernel at its session-7 best (cap 128,
#        bench_lanes.py --world-frame); the link frame at caps 0 and 80; where the whole call's fixed
#        cost goes (tests/gpu/fixed_cost.py); the MuJoCo Warp ratio at the defaults (65536 x
#        1000, same process; MuJoCo Warp compiles cold, ~90 s); Nsight Compute's stall reasons
#        of the link-frame kernel.
#   bash tests/gpu/session9.sh second   (~350 s) every CUDA test, the 10^6-reach sweep,
#        the MuJoCo Warp ratio at 131072 x 1000, at the default register caps.
# Cubins compiled here beforehand (python tests/gpu/aot_compile.py .gpu/cache [--scalar], with
# --max-registers 0|80|128 for the variants; --check says whether they match).
set -uo pipefail
export PYTHONPATH=/tmp/site:$PWD PYTHONUNBUFFERED=1
python3 -m pip install -q --no-deps --no-index --no-build-isolation -e . >/dev/null 2>&1 || true
log=$OUT/log.txt
step() { echo "== $(date +%T) $*" | tee -a $log; }
if [ -d .gpu/cache/1.19.0 ]; then mkdir -p ~/.cache/warp && cp -r --update=none .gpu/cache/1.19.0 ~/.cache/warp/; fi
lanes() {  # label, then bench_lanes.py arguments
    label=$1; shift
    timeout 90 python3 tests/gpu/bench_lanes.py --width 1 --batch 131072 --steps 4000 --repeats 1 \
        --no-scalar "$@" 2>>$OUT/err.txt | grep -v "^Module" \
        | sed "s/^{/{\"variant\": \"$label\", /" | tee -a $OUT/bench.jsonl
}
ratio() {  # label, batch
    timeout 240 python3 -m warp_ep.cli bench --model humanoid --batch $2 --steps 1000 \
        --device cuda --kernel simd --vs-mujoco --repeats 2 2>>$OUT/err.txt | grep -v "^Module" \
        | sed "s/^{/{\"variant\": \"$1\", /" | tee -a $OUT/bench.jsonl
}
case "${1:-first}" in
first)
    nvidia-smi --query-gpu=name,clocks.max.sm,memory.total --format=csv,noheader | tee -a $log
    step "defaults: humanoid on the link frame (cap 128), walker on the world frame (no cap)"
    lanes defaults --model humanoid --model humanoid-walk
    step "humanoid on the world-frame kernel at cap 128 (session 7's best: 102.9 M/s)"
    lanes world_cap128 --model humanoid --world-frame --max-registers 128
    for cap in 0 80; do
        step "humanoid on the link frame at cap $cap"
        lanes link_cap$cap --model humanoid --max-registers $cap
    done
    step "the whole call's stages, humanoid 65536 x 1000"
    timeout 60 python3 tests/gpu/fixed_cost.py --model humanoid --batch 65536 --steps 1000 \
        2>>$OUT/err.txt | tee -a $log
    step "bench vs MuJoCo Warp at the defaults, humanoid 65536 x 1000"
    ratio defaults 65536
    step "Nsight Compute: why the link-frame kernel's warps stall (65536 x 200)"
    ncu_bin=$(command -v ncu || ls /usr/local/cuda*/bin/ncu 2>/dev/null | head -1)
    [ -n "$ncu_bin" ] && timeout 90 $ncu_bin --target-processes all -k regex:simulate -c 1 \
        --section WarpStateStats --section SchedulerStats --section Occupancy \
        --section LaunchStats --section MemoryWorkloadAnalysis --section SpeedOfLight \
        python3 tests/gpu/bench_lanes.py --model humanoid --width 1 --batch 65536 --steps 200 \
        --repeats 1 --no-scalar 2>&1 | grep -v "^Module" | tail -150 >> $log ;;
second)
    step "CUDA tests"
    timeout 150 python3 -m pytest -o addopts="" -q -m cuda tests/ \
        -p no:cacheprovider 2>&1 | grep -v "^Module" | tail -30 >> $log
    step "sweep 10^6 reaches, 8 workers"
    timeout 100 bash tests/gpu/sweep_1m.sh 8 2>&1 | tee -a $log
    step "bench vs MuJoCo Warp, humanoid 131072 x 1000"
    ratio "cap_default_131072" 131072 ;;
esac
# third: the first call's headline figures again on another card (H100 if lent): the lane
# kernels' own rates at the defaults, the humanoid on the world-frame kernel, the MuJoCo Warp
# ratio at 65536 x 1000 (3 repeats) and 131072 x 1000.
if [ "${1:-}" = third ]; then
    nvidia-smi --query-gpu=name,clocks.max.sm,memory.total --format=csv,noheader | tee -a $log
    step "defaults: humanoid (link frame, cap 128), walker (world frame, no cap)"
    lanes defaults --model humanoid --model humanoid-walk
    step "humanoid on the world-frame kernel at cap 128"
    lanes world_cap128 --model humanoid --world-frame --max-registers 128
    step "bench vs MuJoCo Warp at the defaults, humanoid 65536 x 1000, 3 repeats"
    timeout 200 python3 -m warp_ep.cli bench --model humanoid --batch 65536 --steps 1000 \
        --device cuda --kernel simd --vs-mujoco --repeats 3 2>>$OUT/err.txt | grep -v "^Module" \
        | sed 's/^{/{"variant": "defaults_r3", /' | tee -a $OUT/bench.jsonl
    step "bench vs MuJoCo Warp at the defaults, humanoid 131072 x 1000"
    ratio defaults_131072 131072
fi
# walker: the world-frame kernel with pass 2 one chain at a time (197 -> 160 registers, 64 B
# spilled at cap 128 instead of 248): the walker uncapped and at cap 128, then the CUDA lane
# parity tests (humanoid on the link frame, walker on the world frame).
if [ "${1:-}" = walker ]; then
    nvidia-smi --query-gpu=name,clocks.max.sm,memory.total --format=csv,noheader | tee -a $log
    for cap in 0 128; do
        step "walker on the world-frame kernel at cap $cap"
        lanes world_cap$cap --model humanoid-walk --max-registers $cap
    done
    step "CUDA lane parity tests"
    timeout 100 python3 -m pytest -o addopts="" -q -m cuda tests/test_cuda.py -k "lane_kernel or layouts" \
        -p no:cacheprovider 2>&1 | grep -v "^Module" | tail -15 >> $log
fi
