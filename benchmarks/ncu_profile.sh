#!/usr/bin/env bash
# Nsight Compute on one time-stepping launch of the engine on CUDA: issue-slot use, occupancy,
# DRAM throughput, L2 hit rate, spills and why warps stall (the sections below).
#   bash benchmarks/ncu_profile.sh [MODEL] [BATCH]     (default: humanoid 65536)
# Profiles the first `simulate` launch of benchmarks/lane_variants.py at one lane per thread:
# its 10-step warm-up of the same batch. Needs a CUDA GPU and ncu (found on PATH, under
# /usr/local/cuda*/bin or /opt/nvidia/nsight-compute, or given as NCU=/path/to/ncu); PYTHON
# (default python3) must have warp-ep installed. The report goes to stdout.
set -uo pipefail
PYTHON=${PYTHON:-python3}
ncu_bin=${NCU:-$(command -v ncu || ls /usr/local/cuda*/bin/ncu /opt/nvidia/nsight-compute/*/ncu 2>/dev/null | head -1)}
if [ -z "$ncu_bin" ]; then
    echo "ncu (Nsight Compute) not found: put it on PATH or set NCU=/path/to/ncu" >&2
    exit 1
fi
"$ncu_bin" --target-processes all -k regex:simulate -c 1 \
    --section WarpStateStats --section SchedulerStats --section Occupancy \
    --section LaunchStats --section MemoryWorkloadAnalysis --section SpeedOfLight \
    "$PYTHON" benchmarks/lane_variants.py --model "${1:-humanoid}" --width 1 \
    --batch "${2:-65536}" --steps 200 --repeats 1
