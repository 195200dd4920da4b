#!/usr/bin/env bash
# Session 7's GPU calls (after .gpu/install.sh), ordered by what issue 7 still owes, the most
# wanted first, so that a machine taken back mid-call still leaves the first answers in $OUT.
#   bash tests/gpu/session7.sh main    (~530 s) the MuJoCo Warp ratio (65536 x 1000, same
#        process), the lane kernel's own rate and its registers (131072 x 4000), the 10^6-reach
#        sweep with 8 workers (with per-shard task times), every CUDA test;
#   bash tests/gpu/session7.sh caps    (~550 s) the one-lane kernel's rate at register caps 0
#        (none), 128, 168, then the MuJoCo Warp ratio and the CUDA tests at the default cap;
#   bash tests/gpu/session7.sh more    (~500 s) ab against .gpu/old (9cf8f80), the
#        memory-pool probe, ncu's bytes, one 65536 shard's
#        profile, the sweep with 16 workers.
# At most 8 files come back from $OUT: log.txt (everything readable), bench.jsonl, err.txt, and
# sweep_1m.sh's gpu.txt, time.txt, summary.txt, sweep_err.txt.
set -uo pipefail
export PYTHONPATH=/tmp/site:$PWD PYTHONUNBUFFERED=1
python3 -m pip install -q --no-deps --no-index --no-build-isolation -e . >/dev/null 2>&1 || true
log=$OUT/log.txt
step() { echo "== $(date +%T) $*" | tee -a $log; }
# cubins compiled here ahead of time (tests/gpu/aot_compile.py), carried in .gpu/cache
if [ -d .gpu/cache/1.19.0 ]; then mkdir -p ~/.cache/warp && cp -rn .gpu/cache/1.19.0 ~/.cache/warp/; fi
case "${1:-main}" in
caps)
    # the one-lane time step's register cap (kernels/simd_step.py): the kernel's own rate at
    # each cap, then the MuJoCo Warp ratio and every CUDA test at the default cap
    best=0; best_rate=0
    for cap in 0 128 168; do
        step "register cap $cap: lane kernel's own rate, 131072 x 4000"
        timeout 90 python3 tests/gpu/bench_lanes.py --max-registers $cap --model humanoid \
            --model humanoid-walk --width 1 --batch 131072 --steps 4000 --repeats 1 --no-scalar \
            2>>$OUT/err.txt | sed "s/^{/{\"register_cap\": $cap, /" | tee -a $OUT/bench.jsonl
        rate=$(grep "\"register_cap\": $cap, \"model\": \"humanoid\"," $OUT/bench.jsonl | tail -1 \
            | python3 -c "import json,sys; print(int(json.loads(sys.stdin.read())['instance_steps_per_s']))" 2>/dev/null || echo 0)
        if [ "$rate" -gt "$best_rate" ]; then best=$cap; best_rate=$rate; fi
    done
    step "best register cap $best ($best_rate /s); bench vs MuJoCo Warp at the default cap, humanoid 65536 x 1000"
    timeout 240 python3 -m warp_ep.cli bench --model humanoid \
        --batch 65536 --steps 1000 --device cuda --kernel simd --vs-mujoco --repeats 2 \
        2>>$OUT/err.txt | tee -a $OUT/bench.jsonl
    step "CUDA tests"
    timeout 150 python3 -m pytest -o addopts="" -q -s -m cuda tests/ \
        -p no:cacheprovider 2>&1 | tail -40 >> $log
    tail -3 $log ;;
main)
    step "bench vs MuJoCo Warp, humanoid 65536 x 1000"
    timeout 150 python3 -m warp_ep.cli bench --model humanoid --batch 65536 --steps 1000 \
        --device cuda --kernel simd --vs-mujoco --repeats 2 2>>$OUT/err.txt | tee -a $OUT/bench.jsonl
    step "lane kernel's own rate, 131072 x 4000 (kernel_info: registers)"
    timeout 60 python3 tests/gpu/bench_lanes.py --model humanoid --width 1 --batch 131072 \
        --steps 4000 --repeats 1 --no-scalar 2>>$OUT/err.txt | tee -a $OUT/bench.jsonl
    step "sweep 10^6 reaches, 8 workers"
    timeout 120 bash tests/gpu/sweep_1m.sh 8 2>&1 | tee -a $log
    step "CUDA tests"
    timeout 200 python3 -m pytest -o addopts="" -q -s -m cuda tests/ -p no:cacheprovider 2>&1 | tail -40 >> $log
    tail -3 $log ;;
more)
    bash tests/gpu/session6.sh ab >>$log 2>&1; cat $OUT/ab.jsonl >> $log; rm -f $OUT/ab.jsonl
    cat $OUT/ab_err.txt >> $OUT/err.txt 2>/dev/null; rm -f $OUT/ab_err.txt
    step "mempool probe"
    timeout 60 python3 tests/gpu/mempool_probe.py 2>>$OUT/err.txt | tee -a $log
    step "ncu"
    NCU_TIMEOUT=100 bash tests/gpu/session6.sh ncu >/dev/null 2>&1; cat $OUT/ncu.txt >> $log; rm -f $OUT/ncu.txt
    step "one 65536 shard's profile"
    timeout 45 python3 tests/perf/reach_shard_profile.py 65536 30 cuda 2>&1 | grep -v "^Warp\|^Module" >> $log
    step "sweep, 16 workers"
    timeout 120 bash tests/gpu/sweep_1m.sh 16 2>&1 | tee -a $log ;;
esac
