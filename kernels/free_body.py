"""A free rigid body per instance (the grasped cylinder): Newton-Euler with a unit quaternion.

State per instance: centre-of-mass position ``x``, orientation ``r`` (unit quaternion, Warp's
(x, y, z, w) order, body frame to world), linear velocity ``v`` and angular velocity ``w``
(both world). The body is a solid cylinder along its body ``z`` axis (per instance: mass,
radius, half height), so its principal inertia about the centre of mass is
``diag(Ix, Ix, Iz)`` with ``Iz = m r^2 / 2`` and ``Ix = m (3 r^2 + h^2) / 12``.

One time step of length ``dt`` (semi-implicit Euler for the translation; the rotation on the
angular momentum, so that a torque-free body keeps it exactly, turned with the angular
velocity of the half-step orientation, which keeps the kinetic energy of a tumbling body from
drifting: 2.5 % in 2 s with the start-of-step velocity, below 1e-5 with the midpoint):

    v += dt (F / m + g);                 x += dt v
    L  = I_w(r) w + dt tau;              r' = exp(dt/2 I_w(r)^-1 L) r
    r  = exp(dt I_w(r')^-1 L) r  (normalised);   w  = I_w(r_new)^-1 L

with ``I_w(r) = R I_body R^T``. The gyroscopic term ``w x I w`` needs no explicit treatment:
it is what ``L`` fixed and ``I_w`` turning with the body give.

The force ``F`` and torque ``tau`` (about the centre of mass) of the current step are
accumulated in ``force`` / ``torque`` by the contacts (hand and table) and cleared after the
step.
"""


from types import SimpleNamespace

import warp as wp


def make_free_body(T: SimpleNamespace, sp: SimpleNamespace) -> SimpleNamespace:
    scalar, vec3, mat33 = T.scalar, T.vec3, T.mat33
    quat = wp.types.quaternion(dtype=scalar)

    @wp.struct
    class FreeBody:
        """Parameters and state of one free cylinder per instance (enabled = 0: none)."""
        enabled: int
        mass: wp.array(dtype=scalar)  # [instance] kg
        radius: wp.array(dtype=scalar)  # [instance] m
        half_height: wp.array(dtype=scalar)  # [instance] m
        pos: wp.array(dtype=vec3)  # [instance] centre of mass, world
        rot: wp.array(dtype=quat)  # [instance] body -> world, unit quaternion (x, y, z, w)
        vel: wp.array(dtype=vec3)  # [instance] linear velocity, world
        omega: wp.array(dtype=vec3)  # [instance] angular velocity, world
        force: wp.array(dtype=vec3)  # [instance] external force of this step (accumulated)
        torque: wp.array(dtype=vec3)  # [instance] external torque about the COM, this step

    @wp.func
    def principal_inertia(b: FreeBody, i: int):
        """(Ix, Iy, Iz) of the solid cylinder about its centre of mass, body frame."""
        m = b.mass[i]
        r = b.radius[i]
        h = scalar(2.0) * b.half_height[i]
        side = m * (scalar(3.0) * r * r + h * h) / scalar(12.0)
        return vec3(side, side, scalar(0.5) * m * r * r)

    @wp.func
    def rotation(b: FreeBody, i: int):
        return wp.quat_to_matrix(b.rot[i])

    @wp.func
    def inverse_inertia_world(R: mat33, principal: vec3):
        inv = mat33(scalar(1.0) / principal[0], scalar(0.0), scalar(0.0),
                    scalar(0.0), scalar(1.0) / principal[1], scalar(0.0),
                    scalar(0.0), scalar(0.0), scalar(1.0) / principal[2])
        return R * inv * wp.transpose(R)

    @wp.func
    def inertia_world(R: mat33, principal: vec3):
        diag = mat33(principal[0], scalar(0.0), scalar(0.0),
                     scalar(0.0), principal[1], scalar(0.0),
                     scalar(0.0), scalar(0.0), principal[2])
        return R * diag * wp.transpose(R)

    @wp.func
    def to_world(b: FreeBody, i: int, local: vec3):
        """World position of a body-frame point."""
        return b.pos[i] + wp.quat_rotate(b.rot[i], local)

    @wp.func
    def to_local(b: FreeBody, i: int, world: vec3):
        """Body-frame coordinates of a world point."""
        return wp.quat_rotate_inv(b.rot[i], world - b.pos[i])

    @wp.func
    def velocity_at(b: FreeBody, i: int, world: vec3):
        """Velocity of the body's material point at world position ``world``."""
        return b.vel[i] + wp.cross(b.omega[i], world - b.pos[i])

    @wp.func
    def add_force(b: FreeBody, i: int, world: vec3, force: vec3):
        """Accumulate a force acting through a world point for this step."""
        b.force[i] = b.force[i] + force
        b.torque[i] = b.torque[i] + wp.cross(world - b.pos[i], force)

    @wp.func
    def rotate_by(r: quat, omega: vec3, dt: scalar):
        """exp(dt omega) r: the exact rotation by a constant world angular velocity."""
        speed = wp.length(omega)
        out = r
        if speed > scalar(1e-12):
            turn = wp.quat_from_axis_angle(omega / speed, speed * dt)
            out = wp.normalize(turn * r)
        return out

    @wp.func
    def integrate(b: FreeBody, i: int, gravity: vec3, dt: scalar):
        """One semi-implicit Euler step (module docstring); clears the accumulated wrench."""
        m = b.mass[i]
        v = b.vel[i] + dt * (b.force[i] / m + gravity)
        b.vel[i] = v
        b.pos[i] = b.pos[i] + dt * v
        principal = principal_inertia(b, i)
        R = wp.quat_to_matrix(b.rot[i])
        momentum = inertia_world(R, principal) * b.omega[i] + dt * b.torque[i]
        omega = inverse_inertia_world(R, principal) * momentum
        # turn with the angular velocity of the half-step orientation (explicit midpoint)
        r_half = rotate_by(b.rot[i], omega, scalar(0.5) * dt)
        omega = inverse_inertia_world(wp.quat_to_matrix(r_half), principal) * momentum
        r_new = rotate_by(b.rot[i], omega, dt)
        b.rot[i] = r_new
        b.omega[i] = inverse_inertia_world(wp.quat_to_matrix(r_new), principal) * momentum
        b.force[i] = vec3()
        b.torque[i] = vec3()

    @wp.func
    def is_finite(b: FreeBody, i: int):
        p = b.pos[i]
        v = b.vel[i]
        w = b.omega[i]
        ok = bool(True)
        for c in range(3):
            if not (wp.isfinite(p[c]) and wp.isfinite(v[c]) and wp.isfinite(w[c])):
                ok = False
        return ok

    @wp.func
    def kinetic_energy(b: FreeBody, i: int):
        v = b.vel[i]
        w = b.omega[i]
        R = wp.quat_to_matrix(b.rot[i])
        return scalar(0.5) * (b.mass[i] * wp.dot(v, v)
                              + wp.dot(w, inertia_world(R, principal_inertia(b, i)) * w))

    @wp.func
    def energy(b: FreeBody, i: int, gravity: vec3):
        """Kinetic + gravitational energy of the body."""
        return kinetic_energy(b, i) - b.mass[i] * wp.dot(gravity, b.pos[i])

    return SimpleNamespace(FreeBody=FreeBody, quat=quat, principal_inertia=principal_inertia,
                           rotation=rotation, inertia_world=inertia_world,
                           inverse_inertia_world=inverse_inertia_world, to_world=to_world,
                           to_local=to_local, velocity_at=velocity_at, add_force=add_force,
                           rotate_by=rotate_by, integrate=integrate, is_finite=is_finite,
                           kinetic_energy=kinetic_energy, energy=energy)
