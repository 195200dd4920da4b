"""The Warp structs the kernels share: the static model and the per-instance scratch.

``ModelArrays`` mirrors :class:`warp_ep.models.Model` (uploaded once, shared by every instance);
``Scratch`` holds per-(instance, body) working memory of the kinematics and dynamics, indexed
``[instance, body]``.
"""


from types import SimpleNamespace

import warp as wp


def make_structs(T: SimpleNamespace) -> SimpleNamespace:
    scalar, vec3, vec6, mat33 = T.scalar, T.vec3, T.vec6, T.mat33

    @wp.struct
    class ModelArrays:
        n_dof: int
        n_springs: int
        parent: wp.array(dtype=wp.int32)
        joint_type: wp.array(dtype=wp.int32)
        joint_axis: wp.array(dtype=vec3)
        joint_pos: wp.array(dtype=vec3)
        joint_rot: wp.array(dtype=mat33)
        joint_lower: wp.array(dtype=scalar)
        joint_upper: wp.array(dtype=scalar)
        body_mass: wp.array(dtype=scalar)
        body_com: wp.array(dtype=vec3)
        body_inertia: wp.array(dtype=mat33)
        spring_body_a: wp.array(dtype=wp.int32)
        spring_point_a: wp.array(dtype=vec3)
        spring_body_b: wp.array(dtype=wp.int32)
        spring_point_b: wp.array(dtype=vec3)
        spring_dof: wp.array(dtype=wp.int32)
        n_contacts: int
        contact_body: wp.array(dtype=wp.int32)
        contact_point: wp.array(dtype=vec3)
        contact_radius: wp.array(dtype=scalar)
        # joint frames (kinematics.py): axes with the joint axis on z, and the model's
        # body-frame data re-expressed there (host-precomputed, warp_ep.simulator.joint_frames)
        joint_frame_axes: wp.array(dtype=mat33)  # A_b, joint-frame axes in the body frame
        frame_offset_rot: wp.array(dtype=mat33)  # C_b = A_p^T joint_rot_b A_b
        frame_offset_pos: wp.array(dtype=vec3)  # r_b = A_p^T joint_pos_b
        frame_com: wp.array(dtype=vec3)  # A_b^T body_com_b
        frame_inertia: wp.array(dtype=mat33)  # A_b^T body_inertia_b A_b (about the COM)
        ee_body: int
        ee_point: vec3
        gravity: vec3

    @wp.struct
    class Scratch:
        # world pose and velocity, which springs and contacts read
        rot: wp.array2d(dtype=mat33)  # body frame rotation R_b (world)
        pos: wp.array2d(dtype=vec3)  # body origin x_b (world)
        vel: wp.array2d(dtype=vec6)  # body spatial velocity, world frame at the world origin
        # what springs and contacts write
        f_ext: wp.array2d(dtype=vec6)  # external spatial force, world frame at the world origin
        tau: wp.array2d(dtype=scalar)  # generalised force applied directly at joint b
        # joint frames (kinematics.py) and the ABA in them (dynamics.py)
        frame_rot: wp.array2d(dtype=mat33)  # Q_b, joint-frame axes (world)
        rel_rot: wp.array2d(dtype=mat33)  # E_b, joint-frame axes in the parent's joint frame
        rel_pos: wp.array2d(dtype=vec3)  # joint-frame origin in the parent's joint frame
        bias_acc: wp.array2d(dtype=vec6)  # c_b = v_b x S qd_b (joint frame)
        art_ang: wp.array2d(dtype=mat33)  # articulated inertia I^A_b = [[A, B], [B^T, M]]: A
        art_cpl: wp.array2d(dtype=mat33)  # B
        art_lin: wp.array2d(dtype=mat33)  # M
        art_force: wp.array2d(dtype=vec6)  # articulated bias force p^A_b (joint frame)
        u_vec: wp.array2d(dtype=vec6)  # U_b = I^A_b S (a column of I^A_b)
        d_inv: wp.array2d(dtype=scalar)  # 1 / D_b, D_b = S . U_b
        u_scalar: wp.array2d(dtype=scalar)  # u_b = tau_b - S . p^A_b
        acc: wp.array2d(dtype=vec6)  # body spatial acceleration a_b (joint frame)

    return SimpleNamespace(ModelArrays=ModelArrays, Scratch=Scratch)
