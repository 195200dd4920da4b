"""Reach-scoring rate: instances/s of ``score_reach`` on the benchmark input (not a test).

    python benchmarks/score_rate.py [--n 65536] [--repeat 3] [--reference 2000]

The benchmark: 65536 humanoid-like reaches, 201 frames over 1 s, minimum-jerk paths from one
start to uniformly drawn targets plus 1 mm white noise (the noise makes about 50 local speed
maxima per instance, the worst case of the peak counter). ``--reference N`` also times the
per-instance reference (tests/reach_reference.py) on the first N instances. BLAS is held to
one thread (the batched code uses none, but numpy may), so the numbers are for one core.
"""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("OMP_NUM_THREADS", "1")

import argparse  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

from warp_ep.scores import score_reach  # noqa: E402


def benchmark_input(n: int):
    t = np.linspace(0, 1, 201)
    s = 10 * t**3 - 15 * t**4 + 6 * t**5
    start = np.array([0.02, -0.22, 0.67])
    target = np.random.default_rng(0).uniform([0.3, -0.45, 0.95], [0.55, -0.05, 1.35], (n, 3))
    hand = start + s[None, :, None] * (target - start)[:, None, :]
    hand = hand + 1e-3 * np.random.default_rng(1).standard_normal((n, 201, 3))
    return t, hand, target


def best_time(fn, repeat: int) -> tuple[float, float]:
    """Best wall-clock and CPU seconds of ``repeat`` calls (the CPU time is the steadier one on a
    shared machine)."""
    wall = cpu = float("inf")
    for _ in range(repeat):
        start, start_cpu = time.perf_counter(), time.process_time()
        fn()
        wall = min(wall, time.perf_counter() - start)
        cpu = min(cpu, time.process_time() - start_cpu)
    return wall, cpu


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--n", type=int, default=65536, help="instances (default 65536)")
    parser.add_argument("--repeat", type=int, default=3, help="best of this many runs")
    parser.add_argument("--reference", type=int, default=0,
                        help="also time the per-instance reference on this many instances")
    args = parser.parse_args()
    t, hand, target = benchmark_input(args.n)
    score_reach(t, hand[:256], target[:256])  # warm up (caches of the chirp transform)
    seconds, cpu = best_time(lambda: score_reach(t, hand, target), args.repeat)
    print(f"score_reach: {args.n} instances in {seconds:.2f} s = {args.n / seconds:,.0f} "
          f"instances/s (best of {args.repeat}, one core; CPU time {cpu:.2f} s)")
    if args.reference:
        sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
        from reach_reference import score_reach_reference

        m = min(args.reference, args.n)
        ref, _ = best_time(lambda: score_reach_reference(t, hand[:m], target[:m]), 1)
        print(f"reference (loop over instances): {m} instances in {ref:.2f} s = {m / ref:,.0f} "
              f"instances/s; {args.n} would take {args.n * ref / m:.0f} s")


if __name__ == "__main__":
    main()
