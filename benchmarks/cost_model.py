"""Analytic flop and byte count of one Euler step per instance, per model, and its ceilings.

    python benchmarks/cost_model.py

One JSON line per model (arm3, humanoid, humanoid-walk); docs/performance.md quotes them.

How it counts. Flops: every scalar add, subtract, multiply and divide is one flop (an FMA is
two); sqrt, sin and cos are listed apart. Small-matrix products are counted dense (3x3 @ 3x3 =
45, 3x3 @ 3 = 15, 6x6 @ 6 = 66, cross = 9, dot3 = 5, dot6 = 11), the world-frame ABA's
operations with a 6x6 articulated inertia; the link frame's transforms add about 250 per body
(not counted: the GPU runs at a few per cent of its FP32 peak). Bytes: every scalar element of
a per-instance global array (state, scratch, parameters) read or written is counted each time
the source accesses it, at 4 bytes (float32), with no credit for caches: on a GPU with
instance scratch in global memory this is the DRAM-or-L2 traffic; on the CPU one humanoid
group's scratch stays in L1/L2, so bytes do not limit it there. Shared model data (the same for
every instance, read-only, cache resident) is not counted. Revolute joints, muscle springs on
two moving bodies, every contact sphere in contact (the upper bound).

``bytes_lanes``: the world-frame lane kernel as the CPU runs it (kernels/simd.py,
simd_contacts.py, simd_step.py; separate kinematics, velocity, spring and ABA passes): per body
rotations, origins, motion subspaces, velocities, velocity-product terms, forces, U, 1/D, u,
accelerations, and an articulated inertia as its 21 independent entries (with the bias force 27
numbers per access). ``bytes_lanes_cuda``: the same kernel at one lane per thread (CUDA), whose
simd.tree_pass fuses kinematics, velocities and each body's spring to its parent (the
velocities reuse the motion subspace in registers, 6 fewer reads per body, and such a spring
reads only K, B, its rest length and its parent's forces), and whose chain links hand their
values on in registers (simd.tree_pass, simd.articulated_body_chained;
``bytes_lanes_cuda_no_chain`` without the hand-over): a body whose parent is the body just done
(b - 1) reads no parent rotation, origin, velocity or (for its spring) forces, 18 + 6 numbers;
where b is that parent's only child, neither b's share of the articulated inertia and bias
force (27) is written nor read back, nor the parent's acceleration (6) stored and reloaded.
``bytes_link``: the link-frame ABA (kernels/simd_link.py, one lane per thread, the models
without ground contact), counted per body from its source by :func:`link_elements`.
"""

import json

from warp_ep.models import get_model

# flops per body
FLOPS_BODY = {"kinematics": 187, "velocities": 54, "pass1b+2": 312 + 295, "pass3": 31}
# flops per muscle spring (+1 sqrt), per contact sphere in contact (+2 sqrt), per dof of step logic
FLOPS_SPRING, FLOPS_SPHERE, FLOPS_DOF = 117, 120, 10
# per-instance elements per body: kinematics 31 (parent R, x; q; writes R, x, S), velocities 25
# (v_p, S, qd; writes v, c), clearing f_ext and tau 7, pass 3 33 (a_p, c, u, U, 1/D, S; writes
# qdd, a); pass 2 reads R, x, v, f_ext, S, tau, c (37) and writes U, 1/D, u (8), besides the
# articulated inertia and bias force (21 + 6 = 27 numbers per access), counted in count()
ELEMS_BODY_FIXED = 31 + 25 + 7 + 37 + 8 + 33
ART_LANES = 21 + 6
# per muscle spring: K, B, rest; R, x and v of both bodies; f_ext of both read and written;
# the rest-length ramp (ramp_from, EP rest length, rest written)
ELEMS_SPRING = 3 + 2 * (9 + 3 + 6) + 2 * 12 + 3
ELEMS_SPRING_IN_PASS = 3 + 12 + 3
ELEMS_BODY_SAVED_IN_PASS = 6
# per sphere: R, x, v of its body, anchor read and written, anchored, normal force, f_ext r/w
ELEMS_SPHERE = 9 + 3 + 6 + 6 + 2 + 1 + 12
# per dof of step logic: Euler (qd, qdd, q read; qd, q written), divergence (q, qd), EP switch
ELEMS_DOF = 5 + 2 + 2


def art_traffic(children, parent, art: int) -> int:
    """Articulated inertia and bias force elements of pass 2: a body reads its sums only if it
    has children; a parent's first-reached child writes them, the others read-modify-write."""
    n = len(parent)
    return sum((art if children[b] else 0) for b in range(n)) + sum(
        (art if b == max(children[parent[b]]) else 2 * art) for b in range(n) if parent[b] >= 0)


def link_elements(model) -> int:
    """Per-instance elements one step of the link-frame kernel touches (muscle springs, one per
    body, joining it to its parent): tree pass q, qd, v and f written (12), a non-chain parent's
    v and f read (12), a spring's K, B, rest and the parent's f written (3 + 6); pass 2 v, f, qd,
    q (non-root), U, 1/D, u written (8), the articulated sums as in the kernel (27 per access,
    none between a chain link and its only child); pass 3 q, v, qd, U, 1/D, u, qdd written,
    the parent's acceleration read and b's written unless handed on (6 each); step logic."""
    parent = list(model.parent)
    n = len(parent)
    children = [[c for c in range(n) if parent[c] == b] for b in range(n)]
    chain_child = [b + 1 < n and parent[b + 1] == b and len(children[b]) == 1 for b in range(n)]
    springs = {int(model.spring_body_b[k]) for k in range(model.n_springs)}
    total = 0
    for b in range(n):
        p = parent[b]
        tree = 2 + 12 + (12 if p >= 0 and p != b - 1 else 0)
        tree += (3 + (6 if p >= 0 else 0)) if b in springs else 0
        second = 12 + 1 + (1 if p >= 0 else 0) + 8
        second += ART_LANES if children[b] and not chain_child[b] else 0
        if p >= 0 and not chain_child[p]:
            second += ART_LANES if b == max(children[p]) else 2 * ART_LANES
        third = 1 + 6 + 1 + 8 + 1 + (6 if p >= 0 and not chain_child[p] else 0)
        third += 0 if chain_child[b] else 6
        total += tree + second + third
    return total + n * ELEMS_DOF + 3 * model.n_springs  # + the rest-length ramp per spring


def count(model) -> dict:
    parent = list(model.parent)
    n = len(parent)
    children = {p: [b for b in range(n) if parent[b] == p] for p in range(n)}
    in_pass = sum(1 for k in range(model.n_springs)  # as warp_ep.simd._springs_in_tree_pass
                  if model.spring_body_a[k] == parent[model.spring_body_b[k]])
    follows = [b for b in range(1, n) if parent[b] == b - 1]
    spring_follows = sum(1 for k in range(model.n_springs)
                         if model.spring_body_b[k] in follows
                         and model.spring_body_a[k] == parent[model.spring_body_b[k]])
    chained = [b for b in follows if len(children[b - 1]) == 1]
    chain_saved = 18 * len(follows) + 6 * spring_follows + (2 * ART_LANES + 12) * len(chained)
    S, C = model.n_springs, model.n_contacts if model.meta.get("base") == "planar" else 0
    flops = n * sum(FLOPS_BODY.values()) + S * FLOPS_SPRING + C * FLOPS_SPHERE + n * FLOPS_DOF
    other = n * ELEMS_BODY_FIXED + S * ELEMS_SPRING + C * ELEMS_SPHERE + n * ELEMS_DOF
    lanes = other + art_traffic(children, parent, ART_LANES)
    lanes_cuda = (lanes - n * ELEMS_BODY_SAVED_IN_PASS
                  - in_pass * (ELEMS_SPRING - ELEMS_SPRING_IN_PASS))
    return {"model": model.name, "bodies": n, "springs": S, "contact_spheres": C,
            "flops": flops, "sincos": n,
            "bytes_lanes": 4 * lanes,
            "chained_links": len(chained),
            "bytes_lanes_cuda_no_chain": 4 * lanes_cuda,
            "bytes_lanes_cuda": 4 * (lanes_cuda - chain_saved),
            "bytes_link": 4 * link_elements(model) if C == 0 else None}


# machine figures of the ceilings: a 2.6 GHz x86-64 core with 2 FMA pipes (2 flops each) per
# lane, the CPU engine's 8 float32 lanes; an H100 SXM (a PCIe card has 2.0 TB/s: x 0.6)
CPU_LANE_FLOPS = 2.6e9 * 4
CPU_LANES = 8
H100_DRAM = 3.35e12  # bytes/s, H100 SXM HBM3
H100_FP32 = 67e12  # flops/s, non-tensor

if __name__ == "__main__":
    for name in ("arm3", "humanoid", "humanoid-walk"):
        c = count(get_model(name))
        c["cpu_one_lane_flop_ceiling_M"] = CPU_LANE_FLOPS / c["flops"] / 1e6
        c["cpu_8_lane_flop_ceiling_M"] = c["cpu_one_lane_flop_ceiling_M"] * CPU_LANES
        c["h100_dram_ceiling_lanes_cuda_M"] = H100_DRAM / c["bytes_lanes_cuda"] / 1e6
        if c["bytes_link"]:
            c["h100_dram_ceiling_link_M"] = H100_DRAM / c["bytes_link"] / 1e6
        c["h100_flop_ceiling_M"] = H100_FP32 / c["flops"] / 1e6
        print(json.dumps({k: (round(v, 2) if isinstance(v, float) else v)
                          for k, v in c.items()}))
