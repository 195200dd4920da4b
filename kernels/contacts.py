"""Penalty contact of body-fixed spheres with the ground plane, with stiction (and, through
``Contact.obj``, of the hand with the free cylinder: kernels/object_contacts.py; through
``Contact.boxes``, of the body's capsules with static boxes: kernels/box_contacts.py).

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
shared constants are unstable: see ``warp_ep.batch.Ground``).

Forces act at ``p`` as external spatial forces on the body (``J^T f``). Anchors are state,
updated once per time step (at the step's first force evaluation).

The CPU SIMD fast path repeats this contact law over lanes of 8 instances (simd_contacts.py); a
change here needs the same change there (tests/test_simd.py holds the two to each other).
"""

from types import SimpleNamespace

import warp as wp


def make_contacts(T: SimpleNamespace, sp, st, kin, objc, boxc):
    scalar, vec3 = T.scalar, T.vec3
    ModelArrays, Scratch = st.ModelArrays, st.Scratch
    ObjectContact = objc.ObjectContact
    BoxContact = boxc.BoxContact

    @wp.struct
    class Contact:
        """Contact law (shared) and the stiction anchors of every (instance, sphere)."""
        enabled: int
        normal: vec3  # unit ground normal
        offset: scalar  # the plane n . x = offset
        stiffness: scalar  # k, N / m^1.5
        damping: scalar  # c_d, s / m
        friction: scalar  # mu
        tangential_stiffness: scalar  # k_t, N / m
        tangential_damping: scalar  # b_t, N s / m
        anchor: wp.array2d(dtype=vec3)  # [instance, sphere] anchored contact point
        anchored: wp.array2d(dtype=wp.int32)  # 1 while the sphere touches the ground
        normal_force: wp.array2d(dtype=scalar)  # [instance, sphere] last f_n, N
        sphere_scale: wp.array(dtype=scalar)  # [sphere] factor on k, k_t, b_t (light bodies)
        obj: ObjectContact  # the free cylinder and its contacts (kernels/object_contacts.py)
        boxes: BoxContact  # static boxes against the body's capsules (kernels/box_contacts.py)

    @wp.func
    def sphere_force(m: ModelArrays, i: int, k: int, c: Contact, update: int, s: Scratch):
        """(f_n, world force, contact point) of sphere k; moves the anchor if ``update``."""
        body = m.contact_body[k]
        centre = kin.world_point(i, body, m.contact_point[k], s)
        radius = m.contact_radius[k]
        scale = c.sphere_scale[k]
        k_t = c.tangential_stiffness * scale
        delta = radius - (wp.dot(c.normal, centre) - c.offset)
        point = centre - radius * c.normal
        force = vec3()
        normal_force = scalar(0.0)
        if delta > scalar(0.0):
            v = sp.point_velocity(s.vel[i, body], point)
            normal_force = wp.max(scale * c.stiffness * delta * wp.sqrt(delta)
                                  * (scalar(1.0) - c.damping * wp.dot(c.normal, v)),
                                  scalar(0.0))
            if update != 0 and c.anchored[i, k] == 0:
                c.anchor[i, k] = point
                c.anchored[i, k] = 1
            stretch = point - c.anchor[i, k]
            stretch = stretch - wp.dot(c.normal, stretch) * c.normal
            v_t = v - wp.dot(c.normal, v) * c.normal
            tangential = -k_t * stretch - scale * c.tangential_damping * v_t
            limit = c.friction * normal_force
            size = wp.length(tangential)
            if size > limit:
                tangential = tangential * (limit / size)
                if update != 0:
                    # slide the anchor so the spring alone sits on the cone, behind the point
                    elastic = -k_t * stretch
                    e_size = wp.length(elastic)
                    if e_size > limit:
                        c.anchor[i, k] = point + elastic * (limit / (e_size * k_t))
            force = normal_force * c.normal + tangential
        elif update != 0:
            c.anchored[i, k] = 0
        if update != 0:
            c.normal_force[i, k] = normal_force
        return normal_force, force, point

    @wp.func
    def apply_contacts(m: ModelArrays, i: int, c: Contact, update: int, s: Scratch):
        """Add every contact sphere's ground force, every hand shape's cylinder force and every
        capsule's box forces to s.f_ext (needs kinematics, velocities)."""
        objc.apply_hand_object(m, i, c.obj, update, s)
        if c.enabled != 0:
            for k in range(m.n_contacts):
                normal_force, force, point = sphere_force(m, i, k, c, update, s)
                if normal_force > scalar(0.0):
                    body = m.contact_body[k]
                    s.f_ext[i, body] = s.f_ext[i, body] + sp.force_at(point, force)
        if c.boxes.enabled != 0:  # tested here, so that the struct is copied only when used
            boxc.apply_boxes(m, i, c.boxes, update, s)

    return SimpleNamespace(Contact=Contact, sphere_force=sphere_force,
                           apply_contacts=apply_contacts)
