"""The Warp structs the kernels share: the static model and the per-instance scratch.

``ModelArrays`` mirrors :class:`warp_ep.models.Model` (uploaded once, shared by every instance);
``Scratch`` holds a posture's per-(instance, body) kinematics, indexed ``[instance, body]``.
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
        joint_armature: wp.array(dtype=scalar)  # added to the mass matrix's diagonal
        body_mass: wp.array(dtype=scalar)
        body_com: wp.array(dtype=vec3)
        body_inertia: wp.array(dtype=mat33)
        has_children: wp.array(dtype=wp.int32)  # 1 if some body has this one as parent
        first_child: wp.array(dtype=wp.int32)  # 1 for the highest-numbered child of a parent
        spring_body_a: wp.array(dtype=wp.int32)
        spring_point_a: wp.array(dtype=vec3)
        spring_body_b: wp.array(dtype=wp.int32)
        spring_point_b: wp.array(dtype=vec3)
        spring_dof: wp.array(dtype=wp.int32)
        n_contacts: int
        contact_body: wp.array(dtype=wp.int32)
        contact_point: wp.array(dtype=vec3)
        contact_radius: wp.array(dtype=scalar)
        ee_body: int
        ee_point: vec3
        gravity: vec3

    @wp.struct
    class Scratch:
        """A posture's kinematics, per (instance, body): what the statics and planning kernels
        compute and read (the engine's own scratch is kernels/simd.py's LaneScratch)."""
        rot: wp.array2d(dtype=mat33)  # body world rotation
        pos: wp.array2d(dtype=vec3)  # body world origin
        motion: wp.array2d(dtype=vec6)  # joint motion subspace S_i (world)

    return SimpleNamespace(ModelArrays=ModelArrays, Scratch=Scratch)
