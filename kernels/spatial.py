"""Spatial (6-D) algebra for rigid bodies, written out as small ``@wp.func`` helpers.

Spatial vectors are expressed in world coordinates at the world origin (Featherstone,
*Rigid Body Dynamics Algorithms*, 2008, ch. 2) and stored as 6-vectors ``(angular, linear)``:

* a motion vector ``m = (w, v)``: angular velocity ``w`` and the velocity ``v`` of the body point
  that coincides with the world origin;
* a force vector ``f = (n, f)``: moment ``n`` about the world origin and force ``f``.

Working in world coordinates avoids per-body coordinate transforms: forward kinematics gives each
body's world rotation and origin, and every spatial quantity is formed there directly.

All helpers come from :func:`make_spatial`, called once per precision (float32 / float64) so that
both precisions share one source.
"""


from types import SimpleNamespace

import warp as wp


def make_types(scalar, precision: str) -> SimpleNamespace:
    """The vector and matrix types of one precision, and ``kernel(stage)``, the decorator every
    kernel of that precision uses: one Warp module per (stage, precision), so that a run loads
    only the precision it needs, and no backward (adjoint) code, which nothing here uses."""

    def kernel(stage: str):
        return wp.kernel(enable_backward=False, module=f"warp_ep_{stage}_{precision}")

    return SimpleNamespace(
        precision=precision,
        kernel=kernel,
        scalar=scalar,
        vec3=wp.types.vector(3, scalar),
        vec6=wp.types.vector(6, scalar),
        mat33=wp.types.matrix((3, 3), scalar),
        mat66=wp.types.matrix((6, 6), scalar),
    )


def make_spatial(T: SimpleNamespace) -> SimpleNamespace:
    scalar, vec3, vec6, mat33, mat66 = T.scalar, T.vec3, T.vec6, T.mat33, T.mat66

    @wp.func
    def top(x: vec6):
        """Angular part of a motion vector / moment part of a force vector."""
        return vec3(x[0], x[1], x[2])

    @wp.func
    def bottom(x: vec6):
        """Linear part of a motion vector / force part of a force vector."""
        return vec3(x[3], x[4], x[5])

    @wp.func
    def join(a: vec3, b: vec3):
        return vec6(a[0], a[1], a[2], b[0], b[1], b[2])

    @wp.func
    def skew(v: vec3):
        """[v]x, the matrix with [v]x u = v x u."""
        zero = scalar(0.0)
        return mat33(zero, -v[2], v[1], v[2], zero, -v[0], -v[1], v[0], zero)

    @wp.func
    def cross_motion(m: vec6, x: vec6):
        """m x x for motion vectors: (w x wx, w x vx + v x wx)."""
        w = top(m)
        v = bottom(m)
        return join(wp.cross(w, top(x)), wp.cross(w, bottom(x)) + wp.cross(v, top(x)))

    @wp.func
    def cross_force(m: vec6, f: vec6):
        """m x* f for a force vector: (w x n + v x f, w x f)."""
        w = top(m)
        v = bottom(m)
        return join(wp.cross(w, top(f)) + wp.cross(v, bottom(f)), wp.cross(w, bottom(f)))

    @wp.func
    def force_at(point: vec3, force: vec3):
        """The spatial force of a pure force acting through a world point: (p x f, f)."""
        return join(wp.cross(point, force), force)

    @wp.func
    def point_velocity(m: vec6, point: vec3):
        """Velocity of the body point at world position ``point``: v + w x p."""
        return bottom(m) + wp.cross(top(m), point)

    @wp.func
    def dot6(m: vec6, f: vec6):
        """Power pairing m . f of a motion and a force vector."""
        return wp.dot(m, f)

    @wp.func
    def blocks(a: mat33, b: mat33, c: mat33, d: mat33):
        """The 6x6 matrix [[a, b], [c, d]]."""
        out = mat66()
        for r in range(3):
            for k in range(3):
                out[r, k] = a[r, k]
                out[r, k + 3] = b[r, k]
                out[r + 3, k] = c[r, k]
                out[r + 3, k + 3] = d[r, k]
        return out

    @wp.func
    def rigid_inertia(mass: scalar, com: vec3, inertia_com: mat33):
        """Spatial inertia at the world origin of a body with world COM ``com`` and world
        rotational inertia ``inertia_com`` about its COM:
        I = [[Ic + m [c]x [c]x^T, m [c]x], [m [c]x^T, m 1]]."""
        cx = skew(com)
        cxt = wp.transpose(cx)
        ident = wp.identity(n=3, dtype=scalar)
        return blocks(inertia_com + mass * (cx * cxt), mass * cx, mass * cxt, mass * ident)

    @wp.func
    def axis_angle(axis: vec3, angle: scalar):
        """Rodrigues: R = I cos a + sin a [k]x + (1 - cos a) k k^T for a unit axis k."""
        c = wp.cos(angle)
        s = wp.sin(angle)
        return c * wp.identity(n=3, dtype=scalar) + s * skew(axis) \
            + (scalar(1.0) - c) * wp.outer(axis, axis)

    return SimpleNamespace(top=top, bottom=bottom, join=join, skew=skew,
                           cross_motion=cross_motion, cross_force=cross_force,
                           force_at=force_at, point_velocity=point_velocity, dot6=dot6,
                           blocks=blocks, rigid_inertia=rigid_inertia, axis_angle=axis_angle)
