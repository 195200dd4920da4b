"""Contacts of the body's capsules with static axis-aligned boxes (obstacles: a desk, a table).

Every body capsule (a segment ``a b`` on a body plus a radius ``r``: the arm segments, the palm
and the phalanges, ...) is tested against every box of its instance (centre ``c``, half extents
``h``, friction ``mu``; a few per instance, ``n_boxes[i]`` of them).

Geometry. The box's signed distance (< 0 inside) of a point ``x`` is, with ``q = |x - c| - h``
(per axis),

    sd(x) = |max(q, 0)| + min(max(q_x, q_y, q_z), 0),

a convex function of ``x`` (that of a convex set), so along the capsule's axis
``phi(t) = sd(a + t (b - a))``, ``t in [0, 1]``, is convex too. Its minimum (the axis point
deepest in, or nearest to, the box) is found by a golden-section search (convex => unimodal;
``GOLDEN_ITERATIONS`` shrink the bracket to 0.618^32 = 2e-7 of the segment); it gives the
largest penetration ``delta_max = r - phi_min`` (<= 0: no contact). Then the interval of the
axis where the penetration ``r - phi(t)`` is at least ``(1 - spread) delta_max``, i.e.
``phi(t) <= phi_min + spread delta_max``, is found by bisection on either side of the minimum
(phi is monotone there): short where the axis meets the box at an angle (one point at first
touch), a whole stretch where it runs parallel to a face (a forearm lying on a table). The
contact acts at the interval's two ends, each with half of the capsule's law (half of ``k``,
``k_t`` and ``b_t``): where the interval is one point the halves make the whole law; a capsule
lying flat is carried at both ends of the part that rests on the box, so it rests flat and its
rocking is damped. (With one contact point at the deepest point, or at the middle of a
fixed-width band around it, a dropped capsule rocked from end to end for seconds: its raised end
lost all support at a tilt of a fraction of a milliradian.) With ``spread`` = 1/2 a tilted
capsule's two points carry ``(1 + 2^-1.5) / 2 = 0.68`` of what one point at its deepest would;
the force changes continuously with the tilt. A capsule whose axis midpoint is further from the
box than half its length plus ``r`` cannot touch it (``sd`` is 1-Lipschitz) and is skipped
before any search.

At each end's axis point ``x``: penetration ``delta = r - sd(x)``, the outward normal ``n`` (the
direction from the nearest surface point when outside; the face of least depth when inside),
and the box surface point ``p = x - sd(x) n``, where the force acts.

Law: that of the other contacts (``object_contacts.contact_law``, not a copy): Hunt-Crossley
``f_n = k delta^1.5 (1 + c_d ddelta)`` clipped at 0, a stiction spring anchored (in the world:
the box is static) where the capsule touched down, ``f_t = -k_t (p - a)_t - b_t v_t``, scaled
onto the friction cone ``|f_t| <= mu f_n`` with the anchor sliding behind the point. Each
capsule has its own ``k, c_d, k_t, b_t`` (set from target frequencies and the body's mass on the
host, ``warp_ep.boxes.BoxContactLaw``), each box its own ``mu``. The force acts on the body at
``p`` at every force evaluation (kernels/simd_objects.py); the anchors move, and the per-box total
normal force is recorded, at the step's first evaluation (``update != 0``).
"""

from types import SimpleNamespace

import warp as wp

GOLDEN_ITERATIONS = 32
BISECTION_ITERATIONS = 20


def make_box_contacts(T: SimpleNamespace, sp, objc):
    scalar, vec3, vec6 = T.scalar, T.vec3, T.vec6

    @wp.struct
    class Capsule:
        """A body capsule and its contact law against boxes."""
        body: wp.int32  # the body it sits on
        start: vec3  # segment start, body frame
        end: vec3  # segment end, body frame
        radius: scalar  # m
        stiffness: scalar  # k, N / m^1.5
        damping: scalar  # c_d, s / m
        tangential_stiffness: scalar  # k_t, N / m
        tangential_damping: scalar  # b_t, N s / m

    @wp.struct
    class Box:
        """A static axis-aligned box."""
        center: vec3  # world, m
        half: vec3  # half extents, m
        friction: scalar  # mu of every (capsule, box) pair

    @wp.struct
    class BoxContact:
        """Body capsules against static boxes (enabled = 0: no boxes in this run). Few arrays,
        arrays of structs: the struct travels by value down the force evaluation's calls, so
        a run without boxes pays only for copying it."""
        enabled: int
        spread: scalar  # the contact interval: penetration >= (1 - spread) of the largest
        capsules: wp.array(dtype=Capsule)  # [capsule]
        n_boxes: wp.array(dtype=wp.int32)  # [instance] boxes of this instance
        boxes: wp.array2d(dtype=Box)  # [instance, box]
        anchor: wp.array3d(dtype=vec3)  # [instance, 2 capsule + end, box] stiction anchor, world
        anchored: wp.array3d(dtype=wp.int32)  # 1 while that end touches the box
        normal_force: wp.array2d(dtype=scalar)  # [instance, box] sum of f_n at the last update

    @wp.func
    def box_signed_distance(x: vec3, center: vec3, half: vec3):
        """sd(x) of the module docstring: distance from the box surface, < 0 inside."""
        q = vec3(wp.abs(x[0] - center[0]) - half[0], wp.abs(x[1] - center[1]) - half[1],
                 wp.abs(x[2] - center[2]) - half[2])
        outside = vec3(wp.max(q[0], scalar(0.0)), wp.max(q[1], scalar(0.0)),
                       wp.max(q[2], scalar(0.0)))
        inside = wp.min(wp.max(q[0], wp.max(q[1], q[2])), scalar(0.0))
        return wp.length(outside) + inside

    @wp.func
    def point_box(x: vec3, center: vec3, half: vec3):
        """(sd(x), outward unit normal, nearest surface point) of the point ``x``: outside,
        the surface point is ``x`` clamped to the box and the normal points from it to ``x``;
        inside (or on the surface), the face of least depth ``max_k (|x_k - c_k| - h_k)``."""
        d = x - center
        clamped = vec3(wp.clamp(d[0], -half[0], half[0]), wp.clamp(d[1], -half[1], half[1]),
                       wp.clamp(d[2], -half[2], half[2]))
        gap = d - clamped
        dist = wp.length(gap)
        normal = vec3()
        surface = center + clamped
        if dist > scalar(0.0):
            normal = gap / dist
        else:
            axis = int(0)
            depth = wp.abs(d[0]) - half[0]  # <= 0: minus the depth below face 0
            for k in range(1, 3):
                q = wp.abs(d[k]) - half[k]
                if q > depth:
                    depth = q
                    axis = k
            side = scalar(1.0)
            if d[axis] < scalar(0.0):
                side = scalar(-1.0)
            normal[axis] = side
            surface[axis] = center[axis] + side * half[axis]
            dist = depth
        return dist, normal, surface

    @wp.func
    def axis_distance(a: vec3, b: vec3, t: scalar, center: vec3, half: vec3):
        """phi(t) = sd(a + t (b - a))."""
        return box_signed_distance(a + t * (b - a), center, half)

    @wp.func
    def bisect_level(a: vec3, b: vec3, center: vec3, half: vec3, level: scalar,
                     above: scalar, below: scalar):
        """The axis parameter between ``above`` (distance > level) and ``below`` (<= level)
        where the axis's distance to the box crosses ``level`` (it is monotone in between)."""
        for _it in range(BISECTION_ITERATIONS):
            mid = scalar(0.5) * (above + below)
            if axis_distance(a, b, mid, center, half) > level:
                above = mid
            else:
                below = mid
        return below

    @wp.func
    def segment_box_interval(a: vec3, b: vec3, center: vec3, half: vec3, radius: scalar,
                             spread: scalar):
        """(t_left, t_right, delta_max): the interval of the segment a b (t in [0, 1]) where the
        capsule's penetration ``radius - phi(t)`` is at least ``1 - spread`` of its largest,
        ``delta_max`` (module docstring); t_left = t_right = the minimiser when apart."""
        # golden-section search for the minimiser of the convex phi on [0, 1]
        g = scalar(0.3819660112501051)  # 1 - 1 / golden ratio
        lo = scalar(0.0)
        hi = scalar(1.0)
        t1 = g
        t2 = scalar(1.0) - g
        f1 = axis_distance(a, b, t1, center, half)
        f2 = axis_distance(a, b, t2, center, half)
        for _it in range(GOLDEN_ITERATIONS):
            if f1 <= f2:  # the minimum lies in [lo, t2]
                hi = t2
                t2 = t1
                f2 = f1
                t1 = lo + g * (hi - lo)
                f1 = axis_distance(a, b, t1, center, half)
            else:  # in [t1, hi]
                lo = t1
                t1 = t2
                f1 = f2
                t2 = hi - g * (hi - lo)
                f2 = axis_distance(a, b, t2, center, half)
        t_min = scalar(0.5) * (lo + hi)
        phi_min = axis_distance(a, b, t_min, center, half)
        delta_max = radius - phi_min
        if delta_max <= scalar(0.0):
            return t_min, t_min, delta_max
        level = phi_min + spread * delta_max
        # phi decreases on [0, t_min] and increases on [t_min, 1]: bisect for where it crosses
        # the level on either side
        left = scalar(0.0)
        if axis_distance(a, b, left, center, half) > level:
            left = bisect_level(a, b, center, half, level, scalar(0.0), t_min)
        right = scalar(1.0)
        if axis_distance(a, b, right, center, half) > level:
            right = bisect_level(a, b, center, half, level, scalar(1.0), t_min)
        return left, right, delta_max

    @wp.func
    def may_touch(a: vec3, b: vec3, radius: scalar, center: vec3, half: vec3):
        """False when the capsule cannot reach the box: its axis midpoint is further from it
        than half the axis length plus the radius (sd is 1-Lipschitz)."""
        mid = scalar(0.5) * (a + b)
        return box_signed_distance(mid, center, half) < scalar(0.5) * wp.length(b - a) + radius

    @wp.func
    def end_force(i: int, cap: Capsule, slot: int, j: int, box: Box, x: vec3, c: BoxContact,
                  update: int, body_velocity: vec6):
        """(f_n, force on the body, world point) of one end of the contact interval of capsule
        ``cap`` with box j, at axis point x, carrying half of the capsule's law; ``slot`` =
        2 capsule + end indexes its anchor; ``body_velocity`` the capsule body's spatial
        velocity (world)."""
        dist, normal, point = point_box(x, box.center, box.half)
        delta = cap.radius - dist
        force = vec3()
        f_n = scalar(0.0)
        if delta > scalar(0.0):
            v = sp.point_velocity(body_velocity, point)  # the box is at rest
            if update != 0 and c.anchored[i, slot, j] == 0:
                c.anchor[i, slot, j] = point
                c.anchored[i, slot, j] = 1
            h = scalar(0.5)
            force, f_n, new_stretch = objc.contact_law(
                delta, normal, v, point - c.anchor[i, slot, j], h * cap.stiffness, cap.damping,
                box.friction, h * cap.tangential_stiffness, h * cap.tangential_damping)
            if update != 0:
                c.anchor[i, slot, j] = point - new_stretch
        elif update != 0:
            c.anchored[i, slot, j] = 0
        return f_n, force, point

    @wp.func
    def capsule_box(i: int, k: int, j: int, c: BoxContact, update: int, a: vec3, b: vec3,
                    body_velocity: vec6):
        """(sum of f_n, spatial force on the body at the world origin) of capsule k, its
        segment from ``a`` to ``b`` (world), against box j of instance i: the two ends of the
        contact interval each carry half of the capsule's law."""
        cap = c.capsules[k]
        box = c.boxes[i, j]
        total = scalar(0.0)
        wrench = vec6()
        deepest = scalar(-1.0)
        t_left = scalar(0.0)
        t_right = scalar(0.0)
        if may_touch(a, b, cap.radius, box.center, box.half):
            t_left, t_right, deepest = segment_box_interval(a, b, box.center, box.half,
                                                            cap.radius, c.spread)
        if deepest > scalar(0.0):
            for end in range(2):
                t = t_left
                if end == 1:
                    t = t_right
                f_n, force, point = end_force(i, cap, 2 * k + end, j, box, a + t * (b - a), c,
                                              update, body_velocity)
                if f_n > scalar(0.0):
                    wrench = wrench + sp.force_at(point, force)
                    total = total + f_n
        elif update != 0:
            c.anchored[i, 2 * k, j] = 0
            c.anchored[i, 2 * k + 1, j] = 0
        return total, wrench

    return SimpleNamespace(BoxContact=BoxContact, Capsule=Capsule, Box=Box,
                           box_signed_distance=box_signed_distance,
                           point_box=point_box, segment_box_interval=segment_box_interval,
                           may_touch=may_touch, end_force=end_force, capsule_box=capsule_box)
