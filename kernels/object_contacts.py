"""Contacts with the free cylinder: hand capsules against it, and it against a table plane.

Both use the law of the ground contact (kernels/contacts.py), between two moving bodies:

* normal, Hunt & Crossley: ``f_n = k delta^1.5 (1 + c_d ddelta)``, clipped at 0;
* friction, a stiction spring with Coulomb slip: on touchdown the contact point is anchored to
  the other body (a material point of the cylinder, or of the table); the tangential force is
  ``f_t = -k_t (p - a)_t - b_t v_t`` with ``v_t`` the relative tangential velocity; when
  ``|f_t| > mu f_n`` it is scaled onto the cone and the anchor slides so that the spring
  alone sits on the cone. ``|f_t| <= mu f_n`` always.

Hand shapes are capsules (a segment on a hand body plus a radius; a sphere has both ends
equal), each with its own contact law (the fingertips are 3-4 g bodies and need softer
springs than the palm: see ``warp_ep.objects.HandContact``). A capsule meets the
cylinder at the point of its segment nearest the cylinder's axis segment (Ericson's
segment-segment closest points), tested as a sphere of the capsule's radius against the solid
cylinder (side, cap or rim edge, exact). Both bodies receive equal and opposite forces at the
cylinder's surface point: the hand body through its external force (every force evaluation,
kernels/simd_objects.py), the cylinder through its wrench accumulator (at the step's first
evaluation, ``update != 0``).

The cylinder meets the table plane ``n . x = offset`` at ``n_rim`` points on each of its two
rims, so that it stands, tips and rolls on its edges.
"""


from types import SimpleNamespace

import warp as wp


def make_object_contacts(T: SimpleNamespace, sp, fb):
    scalar, vec3, vec6 = T.scalar, T.vec3, T.vec6
    FreeBody = fb.FreeBody

    @wp.struct
    class ObjectContact:
        """Hand-cylinder and cylinder-table contact (enabled = 0: no cylinder)."""
        enabled: int
        body: FreeBody  # the same arrays as State.body (the cylinder's state)
        n_shapes: int
        shape_body: wp.array(dtype=wp.int32)  # [shape] hand body
        shape_from: wp.array(dtype=vec3)  # [shape] capsule segment start, body frame
        shape_to: wp.array(dtype=vec3)  # [shape] capsule segment end, body frame
        shape_radius: wp.array(dtype=scalar)  # [shape] m
        stiffness: wp.array(dtype=scalar)  # [shape] k, N / m^1.5
        damping: wp.array(dtype=scalar)  # [shape] c_d, s / m
        friction: wp.array(dtype=scalar)  # [shape] mu of the (shape, cylinder) pair
        tangential_stiffness: wp.array(dtype=scalar)  # [shape] k_t, N / m
        tangential_damping: wp.array(dtype=scalar)  # [shape] b_t, N s / m
        anchor: wp.array2d(dtype=vec3)  # [instance, shape] anchor, cylinder frame
        anchored: wp.array2d(dtype=wp.int32)
        normal_force: wp.array2d(dtype=scalar)  # [instance, shape] last f_n on the cylinder, N
        hand_force: wp.array(dtype=vec3)  # [instance] the hand's total force on it (last), N
        table_enabled: int
        table_normal: vec3
        table_offset: scalar
        table_stiffness: scalar
        table_damping: scalar
        table_friction: scalar
        table_tangential_stiffness: scalar
        table_tangential_damping: scalar
        n_rim: int  # contact points per rim
        table_anchor: wp.array2d(dtype=vec3)  # [instance, rim point] world
        table_anchored: wp.array2d(dtype=wp.int32)
        table_force: wp.array(dtype=scalar)  # [instance] total normal force of the table, N

    @wp.func
    def contact_law(delta: scalar, normal: vec3, v_rel: vec3, stretch: vec3, k: scalar,
                    c_d: scalar, mu: scalar, k_t: scalar, b_t: scalar):
        """(force on the first body, f_n, new tangential stretch p - a) of one contact with
        penetration ``delta > 0``, ``normal`` pointing from the second body to the first and
        ``v_rel`` the first body's point velocity relative to the second's."""
        rate = -wp.dot(normal, v_rel)
        f_n = wp.max(k * delta * wp.sqrt(delta) * (scalar(1.0) + c_d * rate), scalar(0.0))
        s_t = stretch - wp.dot(normal, stretch) * normal
        v_t = v_rel - wp.dot(normal, v_rel) * normal
        tangential = -k_t * s_t - b_t * v_t
        limit = mu * f_n
        size = wp.length(tangential)
        new_stretch = s_t
        if size > limit:
            if size > scalar(0.0):
                tangential = tangential * (limit / size)
            elastic = k_t * wp.length(s_t)
            if elastic > limit:
                new_stretch = s_t * (limit / elastic)
        return f_n * normal + tangential, f_n, new_stretch

    @wp.func
    def segment_parameter(p1: vec3, q1: vec3, p2: vec3, q2: vec3):
        """s in [0, 1] of the point p1 + s (q1 - p1) nearest the segment p2 q2 (Ericson 2005,
        Real-Time Collision Detection, 5.1.9)."""
        eps = scalar(1e-12)
        d1 = q1 - p1
        d2 = q2 - p2
        r = p1 - p2
        a = wp.dot(d1, d1)
        e = wp.dot(d2, d2)
        f = wp.dot(d2, r)
        s = scalar(0.0)
        if a > eps:
            c = wp.dot(d1, r)
            if e <= eps:
                s = wp.clamp(-c / a, scalar(0.0), scalar(1.0))
            else:
                b = wp.dot(d1, d2)
                denom = a * e - b * b
                if denom > eps:
                    s = wp.clamp((b * f - c * e) / denom, scalar(0.0), scalar(1.0))
                t = (b * s + f) / e
                if t < scalar(0.0):
                    s = wp.clamp(-c / a, scalar(0.0), scalar(1.0))
                elif t > scalar(1.0):
                    s = wp.clamp((b - c) / a, scalar(0.0), scalar(1.0))
        return s

    @wp.func
    def point_cylinder(x: vec3, radius: scalar, half_height: scalar):
        """Signed distance of the point ``x`` (cylinder frame, axis z) from the solid
        cylinder's surface (< 0 inside), the outward unit normal there, and the surface
        point."""
        rho = wp.sqrt(x[0] * x[0] + x[1] * x[1])
        radial = vec3(scalar(1.0), scalar(0.0), scalar(0.0))
        if rho > scalar(1e-12):
            radial = vec3(x[0] / rho, x[1] / rho, scalar(0.0))
        az = wp.abs(x[2])
        sz = scalar(1.0)
        if x[2] < scalar(0.0):
            sz = scalar(-1.0)
        cap = vec3(scalar(0.0), scalar(0.0), sz)
        dist = scalar(0.0)
        normal = radial
        surface = x
        if rho <= radius and az <= half_height:
            side_depth = radius - rho
            cap_depth = half_height - az
            if side_depth < cap_depth:
                dist = -side_depth
                surface = vec3(radius * radial[0], radius * radial[1], x[2])
            else:
                dist = -cap_depth
                normal = cap
                surface = vec3(x[0], x[1], sz * half_height)
        elif az <= half_height:
            dist = rho - radius
            surface = vec3(radius * radial[0], radius * radial[1], x[2])
        elif rho <= radius:
            dist = az - half_height
            normal = cap
            surface = vec3(x[0], x[1], sz * half_height)
        else:
            surface = vec3(radius * radial[0], radius * radial[1], sz * half_height)
            diff = x - surface
            dist = wp.length(diff)
            normal = diff / dist
        return dist, normal, surface

    @wp.func
    def shape_force_at(i: int, k: int, c: ObjectContact, update: int, a_world: vec3,
                       b_world: vec3, body_velocity: vec6):
        """(f_n, force on the hand body, world point) of hand shape k against the cylinder of
        instance i, the shape's segment running from ``a_world`` to ``b_world`` on a hand body
        of spatial velocity ``body_velocity`` (world); at ``update`` its anchor and normal
        force are kept."""
        b = c.body
        a_local = fb.to_local(b, i, a_world)
        b_local = fb.to_local(b, i, b_world)
        h = b.half_height[i]
        t = segment_parameter(a_local, b_local, vec3(scalar(0.0), scalar(0.0), -h),
                              vec3(scalar(0.0), scalar(0.0), h))
        centre = a_local + t * (b_local - a_local)
        dist, n_local, surface = point_cylinder(centre, b.radius[i], h)
        delta = c.shape_radius[k] - dist
        force = vec3()
        f_n = scalar(0.0)
        point = fb.to_world(b, i, surface)
        if delta > scalar(0.0):
            normal = wp.quat_rotate(b.rot[i], n_local)
            v_rel = sp.point_velocity(body_velocity, point) - fb.velocity_at(b, i, point)
            if update != 0 and c.anchored[i, k] == 0:
                c.anchor[i, k] = surface
                c.anchored[i, k] = 1
            stretch = point - fb.to_world(b, i, c.anchor[i, k])
            force, f_n, new_stretch = contact_law(delta, normal, v_rel, stretch,
                                                  c.stiffness[k], c.damping[k], c.friction[k],
                                                  c.tangential_stiffness[k],
                                                  c.tangential_damping[k])
            if update != 0:
                c.anchor[i, k] = fb.to_local(b, i, point - new_stretch)
        elif update != 0:
            c.anchored[i, k] = 0
        if update != 0:
            c.normal_force[i, k] = f_n
        return f_n, force, point

    @wp.func
    def rim_point(b: FreeBody, i: int, j: int, n_rim: int):
        """Body-frame point j of the 2 n_rim rim points (bottom rim first)."""
        rim = j // n_rim
        angle = scalar(2.0 * wp.pi) * scalar(j - rim * n_rim) / scalar(n_rim)
        z = b.half_height[i]
        if rim == 0:
            z = -z
        r = b.radius[i]
        return vec3(r * wp.cos(angle), r * wp.sin(angle), z)

    @wp.func
    def apply_table(c: ObjectContact, b: FreeBody, i: int):
        """Add the table's force at every rim point to the cylinder's wrench (one per step)."""
        n = c.table_normal
        total = scalar(0.0)
        for j in range(2 * c.n_rim):
            point = fb.to_world(b, i, rim_point(b, i, j, c.n_rim))
            delta = c.table_offset - wp.dot(n, point)
            if delta > scalar(0.0):
                if c.table_anchored[i, j] == 0:
                    c.table_anchor[i, j] = point
                    c.table_anchored[i, j] = 1
                force, f_n, new_stretch = contact_law(
                    delta, n, fb.velocity_at(b, i, point), point - c.table_anchor[i, j],
                    c.table_stiffness, c.table_damping, c.table_friction,
                    c.table_tangential_stiffness, c.table_tangential_damping)
                c.table_anchor[i, j] = point - new_stretch
                fb.add_force(b, i, point, force)
                total = total + f_n
            else:
                c.table_anchored[i, j] = 0
        c.table_force[i] = total

    @wp.func
    def step_object(c: ObjectContact, b: FreeBody, i: int, gravity: vec3, dt: scalar):
        """The table's forces, then one Newton-Euler step of the cylinder ``b`` (State.body,
        the same arrays as ``c.body``; the hand's forces were accumulated by the step's first
        force evaluation)."""
        if b.enabled != 0:
            if c.table_enabled != 0:
                apply_table(c, b, i)
            fb.integrate(b, i, gravity, dt)

    @wp.func
    def grip_force(c: ObjectContact, i: int):
        """Sum of the hand's normal forces on the cylinder at the last update, N."""
        total = scalar(0.0)
        for k in range(c.n_shapes):
            total = total + c.normal_force[i, k]
        return total

    return SimpleNamespace(ObjectContact=ObjectContact, contact_law=contact_law,
                           segment_parameter=segment_parameter, point_cylinder=point_cylinder,
                           shape_force_at=shape_force_at,
                           apply_table=apply_table, step_object=step_object,
                           grip_force=grip_force, rim_point=rim_point)
