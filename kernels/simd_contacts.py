"""Penalty contact of body-fixed spheres with the ground plane, with stiction, over lanes.

Each contact sphere (centre ``c`` on its body, radius ``r``) against the plane ``n . x = d``:
penetration ``delta = r - (n . c - d)``, rate ``ddelta = -n . v``, contact point ``p = c - r n``.

* normal force, Hunt & Crossley (1975): ``f_n = k delta^1.5 (1 + c_d ddelta)``, clipped at 0 so
  the ground never pulls;
* friction, a stiction spring with Coulomb slip: when a sphere touches down its contact point
  is anchored; the tangential force is ``f_t = -k_t (p - a)_t - b_t v_t``. If ``|f_t|`` would
  exceed ``mu f_n`` it is scaled onto the friction cone and the anchor slides along with the
  point, so that below the cone a body truly sticks (no creep) and above it slides with
  Coulomb friction ``mu f_n``. ``|f_t| <= mu f_n`` always.

Each sphere's ``k``, ``k_t`` and ``b_t`` are multiplied by its ``sphere_scale`` (1 for feet;
``m_body / reference_mass`` for spheres on light bodies such as 3-4 g fingertips, on which the
shared constants are unstable: see ``warp_ep.ground.Ground``). Forces act at ``p`` as external
spatial forces on the body (``J^T f``). Anchors are state, updated once per time step (at the
step's first force evaluation).

Over lanes the forces are formed in every lane and masked (``delta > 0``, ``f_n > 0``); the
per-lane decisions on the anchors (touchdown, lift-off, sliding) are short loops over the W
lanes. In the kernels built with objects, :func:`apply_contacts` adds the cylinder's and the
boxes' forces too (simd_objects.py). Held to an independent NumPy form of the law by
tests/test_simd.py.
"""


from types import SimpleNamespace

import warp as wp


def make_simd_contacts(L: SimpleNamespace, ModelArrays, LaneScratch, world_point,
                       objects=None):
    """``objects``: the lane cylinder and boxes (simd_objects.py), whose structs then ride in
    LaneContact and whose forces apply_contacts adds; None: ground contact alone."""
    W = L.width
    real = L.real
    lane, ilane, lane3 = L.lane, L.ilane, L.lane3

    @wp.struct
    class LaneContact:
        enabled: int
        normal: L.vec3  # unit ground normal
        offset: real  # the plane n . x = offset
        stiffness: real  # k, N / m^1.5
        damping: real  # c_d, s / m
        friction: real  # mu
        tangential_stiffness: real  # k_t, N / m
        tangential_damping: real  # b_t, N s / m
        sphere_scale: wp.array(dtype=real)  # [sphere] factor on k, k_t, b_t
        anchor: wp.array2d(dtype=lane3)  # [group, sphere] anchored contact point
        anchored: wp.array2d(dtype=ilane)  # 1 while the sphere touches the ground
        normal_force: wp.array2d(dtype=lane)  # [group, sphere] last f_n, N
        if objects is not None:
            obj: objects.ObjectContact  # the free cylinder and its contacts, per instance
            boxes: objects.BoxContact  # static boxes against the body's capsules

    @wp.func
    def select3(mask: ilane, a: lane3, b: lane3):
        """a in the lanes where mask != 0, b elsewhere."""
        out = b
        for l in range(W):
            if mask[l] != 0:
                for c in range(3):
                    out[c, l] = a[c, l]
        return out

    @wp.func
    def tangent_part(n: L.vec3, x: lane3):
        """x - (n . x) n for the ground normal n."""
        return x - L.scale3(L.broadcast3(n), L.dot3_const(n, x))

    @wp.func
    def sphere_force(m: ModelArrays, g: int, k: int, c: LaneContact, update: int,
                     s: LaneScratch):
        """(f_n, world force (0 where f_n = 0), contact point) of sphere k in every lane; moves
        the anchors if ``update``."""
        body = m.contact_body[k]
        centre = world_point(g, body, m.contact_point[k], s)
        radius = m.contact_radius[k]
        scale = c.sphere_scale[k]
        k_t = c.tangential_stiffness * scale
        n3 = L.broadcast3(c.normal)
        delta = lane(radius + c.offset) - L.dot3_const(c.normal, centre)
        depth = wp.max(delta, lane(real(0.0)))  # delta where in contact, else 0
        point = centre - n3 * radius
        v = L.point_velocity(L.load3(s.vel_w, g, body), L.load3(s.vel_v, g, body), point)
        approach = lane(real(1.0)) - c.damping * L.dot3_const(c.normal, v)
        normal_force = wp.max(L.mul(L.mul(depth, L.sqrt(depth)), approach)
                              * (scale * c.stiffness), lane(real(0.0)))
        anchored = c.anchored[g, k]
        anchor = c.anchor[g, k]
        touching = ilane()
        touchdown = ilane()
        for l in range(W):
            if delta[l] > real(0.0):
                touching[l] = 1
                if anchored[l] == 0:
                    touchdown[l] = 1
        if update != 0:
            anchor = select3(touchdown, point, anchor)
            anchored = touching  # lift-off clears the anchor
        stretch = tangent_part(c.normal, point - anchor)
        v_t = tangent_part(c.normal, v)
        elastic = stretch * (-k_t)
        tangential = elastic - v_t * (scale * c.tangential_damping)
        limit = normal_force * c.friction
        size = L.sqrt(L.dot3(tangential, tangential))
        e_size = L.sqrt(L.dot3(elastic, elastic))
        on_cone = lane(real(1.0))  # factor putting tangential on the cone
        slide = lane()  # factor putting the anchor behind the point, on the cone
        slides = ilane()
        for l in range(W):
            if size[l] > limit[l]:
                on_cone[l] = limit[l] / size[l]
                if e_size[l] > limit[l]:
                    slide[l] = limit[l] / (e_size[l] * k_t)
                    slides[l] = touching[l]
        pushes = lane()  # 1 where f_n > 0: only those lanes get a force
        for l in range(W):
            if normal_force[l] > real(0.0):
                pushes[l] = real(1.0)
        force = L.scale3(L.scale3(n3, normal_force) + L.scale3(tangential, on_cone), pushes)
        if update != 0:
            anchor = select3(slides, point + L.scale3(elastic, slide), anchor)
            c.anchor[g, k] = anchor
            c.anchored[g, k] = anchored
            c.normal_force[g, k] = L.mul(normal_force, pushes)
        return normal_force, force, point

    @wp.func
    def apply_contacts(m: ModelArrays, g: int, c: LaneContact, update: int, s: LaneScratch):
        """Add every contact sphere's ground force (and the cylinder's and boxes' forces, in
        the kernels built with them) to the body's external force."""
        if c.enabled != 0:
            for k in range(m.n_contacts):
                normal_force, force, point = sphere_force(m, g, k, c, update, s)
                body = m.contact_body[k]
                L.store3(s.f_n, g, body, L.load3(s.f_n, g, body) + L.cross3(point, force))
                L.store3(s.f_f, g, body, L.load3(s.f_f, g, body) + force)
        if wp.static(objects is not None):
            objects.apply_objects(g, c.obj, c.boxes, update, s)

    return SimpleNamespace(LaneContact=LaneContact, sphere_force=sphere_force,
                           apply_contacts=apply_contacts)
