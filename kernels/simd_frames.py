"""Energy and hand position of the lane kernel's recorded frames, over lanes.

The lane time step (simd_step.py) records q, qd and the rest lengths in force; this kernel forms
each recorded frame's mechanical energy and end-effector position from them afterwards, one
launch per frame over all groups, with the lane kinematics of simd.py:

    E = sum_b ( 1/2 v_b . I_b v_b  +  1/2 a_b qd_b^2  -  m_b g . c_b )
        +  sum_k 1/2 K_k (l_k - l_r,k)^2

(the mechanical energy of the model and its springs: v_b the body's spatial
velocity, I_b its spatial inertia at the world origin, a_b its joint's armature, c_b its world
centre of mass; l_k the
spring's length, or the joint angle for joint springs), and the hand as the world position
of the model's end-effector point. Frames of stopped lanes are NaN and stay NaN.

The kernel lives in a Warp module of its own: a third caller of ``simd.forward_kinematics`` in
the time step's module makes the compiler stop inlining it into the step, which costs every
step about 10 %.
"""


from types import SimpleNamespace

import warp as wp


def make_simd_frames(L: SimpleNamespace, st: SimpleNamespace, simd: SimpleNamespace):
    real = L.real
    lane = L.lane
    ModelArrays = st.ModelArrays
    LaneParams, LaneScratch = simd.LaneParams, simd.LaneScratch

    @wp.func
    def spring_energy(m: ModelArrays, p: LaneParams, g: int, q: wp.array2d(dtype=lane),
                      rest: wp.array2d(dtype=lane), s: LaneScratch):
        """springs.spring_energy over lanes (needs the lane kinematics in ``s``)."""
        energy = lane()
        for k in range(m.n_springs):
            stretch = lane()
            if p.spring_mode == 0:
                delta = (simd.world_point(g, m.spring_body_b[k], m.spring_point_b[k], s)
                         - simd.world_point(g, m.spring_body_a[k], m.spring_point_a[k], s))
                stretch = L.sqrt(L.dot3(delta, delta)) - rest[g, k]
            else:
                stretch = q[g, m.spring_dof[k]] - rest[g, k]
            energy = energy + real(0.5) * L.mul(p.stiffness[g, k], L.mul(stretch, stretch))
        return energy

    @wp.func
    def mechanical_energy(m: ModelArrays, p: LaneParams, g: int, q: wp.array2d(dtype=lane),
                          qd: wp.array2d(dtype=lane), rest: wp.array2d(dtype=lane),
                          s: LaneScratch):
        """dynamics.mechanical_energy over lanes: kinetic + gravitational + elastic."""
        simd.forward_kinematics(m, p, g, q, s)
        simd.body_velocities(m, g, qd, s)
        energy = lane()
        for b in range(m.n_dof):
            _inertia, com, w, v, mom_top, mom_bottom = simd.body_momentum(m, g, b, s)
            # the armature's 1/2 a qd^2 with the bodies' 1/2 v . I v (it is in the mass matrix)
            kinetic = real(0.5) * (L.dot3(w, mom_top) + L.dot3(v, mom_bottom)
                                   + m.joint_armature[b] * L.mul(qd[g, b], qd[g, b]))
            energy = energy + kinetic - m.body_mass[b] * L.dot3_const(m.gravity, com)
        return energy + spring_energy(m, p, g, q, rest, s)

    @wp.kernel(enable_backward=False, module=f"{simd.module}_frames")
    def frame_outputs(m: ModelArrays, p: LaneParams, q: wp.array2d(dtype=lane),
                      qd: wp.array2d(dtype=lane), rest: wp.array2d(dtype=lane), s: LaneScratch,
                      energy: wp.array(dtype=lane), hand: wp.array2d(dtype=lane)):
        """Energy and hand of one recorded frame (q, qd, rest: [group, dof or spring] views of
        the recorder at that frame; energy [group], hand [group, 3])."""
        g = wp.tid()
        energy[g] = mechanical_energy(m, p, g, q, qd, rest, s)
        point = simd.world_point(g, m.ee_body, m.ee_point, s)
        hand[g, 0] = point[0]
        hand[g, 1] = point[1]
        hand[g, 2] = point[2]

    return SimpleNamespace(frame_outputs=frame_outputs, mechanical_energy=mechanical_energy)
