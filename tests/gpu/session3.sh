#!/usr/bin/env bash
# CUDA tests and the fused-ABA humanoid benchmark (after .gpu/install.sh).
set -uo pipefail
export PYTHONPATH=/tmp/site:$PWD
python3 -m pip install -q --no-deps --no-index --no-build-isolation -e . >/dev/null 2>&1 || true
nvidia-smi --query-gpu=name --format=csv,noheader | tee -a $OUT/gpu.txt
python3 -m pytest -q -m cuda tests/test_cuda.py -p no:cacheprovider 2>&1 | tail -15 | tee $OUT/cuda_tests.txt
python3 tests/gpu/bench_layout.py --model humanoid --model humanoid-walk --batch 32768 --batch 131072 --steps 200 2>>$OUT/bench_err.txt | tee -a $OUT/layout.jsonl
