"""Instance status words, one meaning everywhere (kernels, trajectories, stores, reports).

``RUNNING``: still being simulated (after the run: not settled by its end); ``SETTLED``: at
its last EP with every joint slower than the settle speed; ``DIVERGED``: its state became
non-finite or faster than the speed bound, and it was stopped; ``FALLEN``: the fall test's
body dropped below its height, and it was stopped.
"""

RUNNING = 0
SETTLED = 1
DIVERGED = 2
FALLEN = 3
STATUS_NAMES = {RUNNING: "running", SETTLED: "settled", DIVERGED: "diverged", FALLEN: "fallen"}
