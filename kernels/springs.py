"""Spring geometry of a posture, for the statics and the planner: each spring's world
attachment points and length (paper Eq. 4-5).

Spring ``k`` joins point ``a`` on body ``A`` to point ``b`` on body ``B`` (muscle mode, the
paper's); its length is ``l = |b - a|``. The spring law itself, Eq. 6
``F = K (l - l_r) + B dl/dt`` (and joint mode's ``tau = -K (q - q_r) - B qd``), is the
engine's: kernels/simd.py ``spring_force`` and ``apply_springs``. ``MUSCLE`` and ``JOINT``
name the two modes everywhere.
"""


from types import SimpleNamespace

import warp as wp

MUSCLE = 0
JOINT = 1


def make_springs(T: SimpleNamespace, sp: SimpleNamespace, st: SimpleNamespace,
                 kin: SimpleNamespace):
    ModelArrays, Scratch = st.ModelArrays, st.Scratch

    @wp.func
    def spring_geometry(m: ModelArrays, i: int, k: int, s: Scratch):
        """World attachment points a, b of spring k (needs forward kinematics first)."""
        a = kin.world_point(i, m.spring_body_a[k], m.spring_point_a[k], s)
        b = kin.world_point(i, m.spring_body_b[k], m.spring_point_b[k], s)
        return a, b

    @wp.func
    def spring_length(m: ModelArrays, i: int, k: int, s: Scratch):
        a, b = spring_geometry(m, i, k, s)
        return wp.length(b - a)

    return SimpleNamespace(spring_geometry=spring_geometry, spring_length=spring_length)
