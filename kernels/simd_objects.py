"""The free cylinder and static boxes inside the lane kernels, one lane at a time.

Their contacts touch few lanes and branch on geometry (closest points of segments, the face of
a box, the rim of a cylinder), so they are not written over lanes: per lane, the body's pose
and velocity are read out of the lane scratch as scalars, the contact laws of
object_contacts.py (hand capsules against the cylinder, :func:`shape_force_at`) and
box_contacts.py (body capsules against boxes, :func:`capsule_box`) give the forces, and each
force goes back into that lane's external force on the body, ``(p x f, f)`` at the world
origin as the springs' and the ground's. The cylinder's Newton-Euler step is free_body.py's.

The cylinder's and the boxes' arrays are those structs (scalar, per instance): lane l of
group g is instance ``i = g W + l``, and warp_ep/simd.py pads them to whole groups with copies
of instance 0, as it pads the lanes. Only the time steps built with ``objects`` (their own Warp
modules) carry them: runs without a cylinder or boxes compile none of this.
"""


from types import SimpleNamespace

import warp as wp


def make_simd_objects(L: SimpleNamespace, K: SimpleNamespace, LaneScratch):
    """``K``: the posture kernels of the lanes' precision (their structs and contact laws)."""
    W, real = L.width, L.real
    vec3, vec6, mat33 = K.types.vec3, K.types.vec6, K.types.mat33
    sp, objc, boxc, fb = K.spatial, K.object_contacts, K.box_contacts, K.free_body
    ObjectContact, BoxContact = objc.ObjectContact, boxc.BoxContact

    @wp.func
    def instance(g: int, l: int):
        return g * W + l

    @wp.func
    def lane_vec3(a: L.Comp, g: int, b: int, l: int):
        return vec3(a[g, b, 0][l], a[g, b, 1][l], a[g, b, 2][l])

    @wp.func
    def lane_point(g: int, body: int, point: vec3, l: int, s: LaneScratch):
        """World position, in lane l, of the body-frame point ``point`` of ``body``."""
        R = mat33(s.rot[g, body, 0][l], s.rot[g, body, 1][l], s.rot[g, body, 2][l],
                  s.rot[g, body, 3][l], s.rot[g, body, 4][l], s.rot[g, body, 5][l],
                  s.rot[g, body, 6][l], s.rot[g, body, 7][l], s.rot[g, body, 8][l])
        return lane_vec3(s.pos, g, body, l) + R * point

    @wp.func
    def lane_velocity(g: int, body: int, l: int, s: LaneScratch):
        """The body's spatial velocity (w, v at the world origin) in lane l."""
        w = lane_vec3(s.vel_w, g, body, l)
        v = lane_vec3(s.vel_v, g, body, l)
        return vec6(w[0], w[1], w[2], v[0], v[1], v[2])

    @wp.func
    def add_wrench(g: int, body: int, l: int, wrench: vec6, s: LaneScratch):
        """Lane l's external force on ``body`` += ``wrench`` (moment, force; world origin)."""
        for c in range(3):
            moment = s.f_n[g, body, c]
            moment[l] = moment[l] + wrench[c]
            s.f_n[g, body, c] = moment
            force = s.f_f[g, body, c]
            force[l] = force[l] + wrench[3 + c]
            s.f_f[g, body, c] = force

    @wp.func
    def hand_object(g: int, l: int, obj: ObjectContact, update: int, s: LaneScratch):
        """object_contacts.apply_hand_object for lane l: every hand shape's cylinder force on
        its body; at ``update`` the opposite force into the cylinder's wrench of the step."""
        i = instance(g, l)
        total = vec3()
        for k in range(obj.n_shapes):
            body = obj.shape_body[k]
            f_n, force, point = objc.shape_force_at(
                i, k, obj, update, lane_point(g, body, obj.shape_from[k], l, s),
                lane_point(g, body, obj.shape_to[k], l, s), lane_velocity(g, body, l, s))
            if f_n > real(0.0):
                add_wrench(g, body, l, sp.force_at(point, force), s)
                total = total - force
                if update != 0:
                    fb.add_force(obj.body, i, point, -force)
        if update != 0:
            obj.hand_force[i] = total

    @wp.func
    def solid_boxes(g: int, l: int, boxes: BoxContact, update: int, s: LaneScratch):
        """box_contacts.apply_boxes for lane l: every capsule against every box of the
        instance; at ``update`` each box's total normal force."""
        i = instance(g, l)
        for j in range(boxes.n_boxes[i]):
            total = real(0.0)
            for k in range(boxes.capsules.shape[0]):
                body = boxes.capsules[k].body
                f_n, wrench = boxc.capsule_box(
                    i, k, j, boxes, update, lane_point(g, body, boxes.capsules[k].start, l, s),
                    lane_point(g, body, boxes.capsules[k].end, l, s),
                    lane_velocity(g, body, l, s))
                add_wrench(g, body, l, wrench, s)
                total = total + f_n
            if update != 0:
                boxes.normal_force[i, j] = total

    @wp.func
    def apply_objects(g: int, obj: ObjectContact, boxes: BoxContact, update: int,
                      s: LaneScratch):
        """The cylinder's and the boxes' forces on the bodies of every lane (needs the
        kinematics and body velocities of the step)."""
        for l in range(W):
            if obj.enabled != 0:
                hand_object(g, l, obj, update, s)
            if boxes.enabled != 0:
                solid_boxes(g, l, boxes, update, s)

    @wp.func
    def step_object(obj: ObjectContact, g: int, l: int, gravity: vec3, dt: real):
        """Lane l's cylinder: the table's forces, then one Newton-Euler step."""
        objc.step_object(obj, obj.body, instance(g, l), gravity, dt)

    @wp.func
    def object_finite(obj: ObjectContact, g: int, l: int):
        ok = bool(True)
        if obj.enabled != 0:
            ok = fb.is_finite(obj.body, instance(g, l))
        return ok

    return SimpleNamespace(ObjectContact=ObjectContact, BoxContact=BoxContact,
                           instance=instance, apply_objects=apply_objects,
                           step_object=step_object, object_finite=object_finite)
