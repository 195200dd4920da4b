#!/usr/bin/env bash
# Issue 7, block-per-instance against thread-per-instance (after .gpu/install.sh):
#   bash tests/gpu/session_block.sh [extra bench_block.py arguments]
# Writes $OUT/gpu.txt, $OUT/block_tests.txt, $OUT/block.jsonl (and stderr in $OUT/bench_err.txt).
set -uo pipefail
export PYTHONPATH=/tmp/site:$PWD PYTHONUNBUFFERED=1
python3 -m pip install -q --no-deps --no-index --no-build-isolation -e . >/dev/null 2>&1 || true
nvidia-smi --query-gpu=name,clocks.max.sm,memory.total --format=csv,noheader | tee -a $OUT/gpu.txt
python3 -m pytest -q -m cuda tests/test_block_kernel.py -p no:cacheprovider 2>&1 | tail -5 \
    | tee $OUT/block_tests.txt
python3 tests/gpu/bench_block.py "$@" 2>>$OUT/bench_err.txt | tee -a $OUT/block.jsonl
tail -5 $OUT/bench_err.txt
