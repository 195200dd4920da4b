"""MuJoCo as the oracle: the exported MJCF, same springs and ramp, the same integrator in both
(semi-implicit Euler, the engine's default, with MuJoCo's implicit damping off; RK4; and the
engine's "eulerdamp", against MuJoCo's implicitfast and against its Euler with eulerdamp on,
the springs' damping moved onto the joints); joint armature in both."""

from dataclasses import replace

import numpy as np
import pytest

pytest.importorskip("mujoco")

from warp_ep import mujoco_ref, plan  # noqa: E402
from warp_ep.batch import Batch, rest_lengths, simulate  # noqa: E402
from warp_ep.errors import InputError  # noqa: E402
from warp_ep.models import get_model  # noqa: E402

ARM = get_model("arm3")


def random_reaches(N, seed):
    rng = np.random.default_rng(seed)
    targets = np.column_stack([rng.uniform(0.3, 0.55, N), rng.uniform(-0.4, 0.1, N)])
    ep_q = plan.minimum_energy_posture(ARM, targets).q
    K = rng.uniform(2e3, 2e4, size=(N, 3))
    B = rng.uniform(50, 600, size=(N, 3))
    T = rng.integers(100, 600, size=N)
    return ep_q, K, B, T


#: (integrator, precision) -> the largest joint-angle difference (rad) allowed after 1 s
PARITY_TOLERANCE = {("euler", "float64"): 1e-9, ("euler", "float32"): 1e-3,
                    ("rk4", "float64"): 1e-6, ("rk4", "float32"): 1e-3,
                    ("eulerdamp", "float64"): 1e-9, ("eulerdamp", "float32"): 1e-3}
#: the engine's integrator -> MuJoCo's with the same update (test_eulerdamp_matches_mujoco:
#: MuJoCo's implicitfast solves the same (M + h B J^T J) qacc = f as "eulerdamp", J^T J being
#: diagonal for springs that each span one joint)
MUJOCO_INTEGRATOR = {"euler": "Euler", "rk4": "RK4", "eulerdamp": "implicitfast"}


@pytest.mark.parametrize("integrator, precision", list(PARITY_TOLERANCE))
def test_arm3_matches_mujoco(integrator, precision):
    N = 4
    ep_q, K, B, T = random_reaches(N, seed=11)
    batch = Batch.build(ARM, ep_q, stiffness=K, damping=B, ramp_steps=T)
    ours = simulate(batch, duration=1.0, dt=1e-3, integrator=integrator, precision=precision,
                    record_every=10)
    # the same rest lengths, computed once in float64, drive MuJoCo
    l_init = rest_lengths(ARM, batch.q_initial, K)
    l_ep = rest_lengths(ARM, ep_q, K)
    ref = mujoco_ref.simulate(ARM, batch.q_initial, batch.qd_initial, K, B, l_init, l_ep, T,
                              steps=1000, dt=1e-3, integrator=MUJOCO_INTEGRATOR[integrator],
                              record_every=10)
    assert np.abs(ref["q"][:, -1] - ref["q"][:, 0]).max() > 0.5  # the arm really moved
    err = np.abs(ours.q - ref["q"]).max()
    assert err < PARITY_TOLERANCE[integrator, precision], err


@pytest.mark.parametrize("precision", ["float64", "float32"])
def test_humanoid_reach_matches_mujoco_euler(precision):
    """The 33-DOF humanoid (fixed pelvis, every spring, the hand) on the default integrator:
    every joint ramped to a random posture near the start, 1 s."""
    model = get_model("humanoid")
    rng = np.random.default_rng(5)
    N = 2
    q0 = np.tile(model.q_initial, (N, 1))
    ep_q = q0 + rng.uniform(-0.3, 0.3, size=q0.shape)
    ep_q = np.clip(ep_q, model.joint_lower, model.joint_upper)
    # the model's own springs (sized per segment: explicit damping on the light fingers is
    # stable only at their small B), each scaled by up to +-30 %
    K = model.spring_stiffness * rng.uniform(0.7, 1.3, size=(N, model.n_springs))
    B = model.spring_damping * rng.uniform(0.7, 1.3, size=(N, model.n_springs))
    T = np.array([200, 400])
    batch = Batch.build(model, ep_q, stiffness=K, damping=B, ramp_steps=T)
    ours = simulate(batch, duration=1.0, dt=1e-3, precision=precision, record_every=10)
    l_init = rest_lengths(model, batch.q_initial, K)
    l_ep = rest_lengths(model, ep_q, K)
    ref = mujoco_ref.simulate(model, batch.q_initial, batch.qd_initial, K, B, l_init, l_ep, T,
                              steps=1000, dt=1e-3, integrator="Euler", record_every=10)
    assert np.abs(ref["q"][:, -1] - ref["q"][:, 0]).max() > 0.2  # the body really moved
    err = np.abs(ours.q - ref["q"]).max()
    assert err < PARITY_TOLERANCE["euler", precision], err


def test_mujoco_parity_without_gravity_and_with_large_velocities():
    from dataclasses import replace

    model = replace(ARM, gravity=np.zeros(3))
    rng = np.random.default_rng(4)
    N = 3
    q0 = np.clip(ARM.q_initial + rng.uniform(-0.3, 0.3, (N, 3)), ARM.joint_lower,
                 ARM.joint_upper)
    qd0 = rng.normal(scale=3.0, size=(N, 3))
    K = rng.uniform(1e3, 1e4, (N, 3))
    B = rng.uniform(10, 100, (N, 3))
    batch = Batch.build(model, q0, q_initial=q0, qd_initial=qd0, stiffness=K, damping=B,
                        ramp_steps=1, rest_mode="kinematic")
    ours = simulate(batch, duration=1.0, integrator="rk4", precision="float64", record_every=50)
    l0 = rest_lengths(model, q0, K, mode="kinematic")
    ref = mujoco_ref.simulate(model, q0, qd0, K, B, l0, l0, np.ones(N, dtype=int), steps=1000,
                              record_every=50, gravity=False)
    assert np.abs(ours.q - ref["q"]).max() < 1e-6


def with_armature(model, seed):
    """``model`` with a random armature of 0.01-0.05 kg m^2 on every joint (kg on a slide)."""
    rng = np.random.default_rng(seed)
    return replace(model, joint_armature=rng.uniform(0.01, 0.05, model.n_dof))


def humanoid_reaches(model, N=2, seed=5):
    """test_humanoid_reach_matches_mujoco_euler's batch: every joint ramped to a random posture
    near the start, the model's own springs each scaled by up to +-30 %."""
    rng = np.random.default_rng(seed)
    q0 = np.tile(model.q_initial, (N, 1))
    ep_q = np.clip(q0 + rng.uniform(-0.3, 0.3, size=q0.shape), model.joint_lower,
                   model.joint_upper)
    K = model.spring_stiffness * rng.uniform(0.7, 1.3, size=(N, model.n_springs))
    B = model.spring_damping * rng.uniform(0.7, 1.3, size=(N, model.n_springs))
    return ep_q, K, B, np.array([200, 400])[:N]


def engine_and_mujoco(model, ep_q, K, B, T, engine, **mujoco_options):
    """q of 1 s on the engine (float64, integrator ``engine``) and in MuJoCo
    (mujoco_ref.simulate's ``mujoco_options``)."""
    batch = Batch.build(model, ep_q, stiffness=K, damping=B, ramp_steps=T)
    ours = simulate(batch, duration=1.0, dt=1e-3, integrator=engine, precision="float64",
                    record_every=10)
    l_init = rest_lengths(model, batch.q_initial, K)
    l_ep = rest_lengths(model, ep_q, K)
    ref = mujoco_ref.simulate(model, batch.q_initial, batch.qd_initial, K, B, l_init, l_ep, T,
                              steps=1000, dt=1e-3, record_every=10, **mujoco_options)
    assert np.abs(ref["q"][:, -1] - ref["q"][:, 0]).max() > 0.2  # it really moved
    return ours.q, ref["q"]


def parity_cases():
    arm = with_armature(ARM, seed=1)
    humanoid = with_armature(get_model("humanoid"), seed=2)
    ep_q, K, B, T = random_reaches(4, seed=11)
    return {"arm3": (arm, ep_q, K, B, T), "humanoid": (humanoid, *humanoid_reaches(humanoid))}


PARITY_CASES = parity_cases()


@pytest.mark.parametrize("name", list(PARITY_CASES))
def test_armature_matches_mujoco_euler(name):
    """Armature alone (damping explicit in both): the engine's "euler" in float64 against
    MuJoCo's Euler with eulerdamp off, the armature exported as each joint's ``armature``
    (measured: 7e-16 rad for arm3, 6e-11 for the humanoid, as much as without armature; the
    engine without the armature is 0.16 and 0.29 rad off)."""
    model, ep_q, K, B, T = PARITY_CASES[name]
    ours, ref = engine_and_mujoco(model, ep_q, K, B, T, "euler", integrator="Euler")
    assert np.abs(ours - ref).max() < 1e-9, np.abs(ours - ref).max()
    # and the armature matters at that tolerance: without it the engine is far off
    bare, _ = engine_and_mujoco(replace(model, joint_armature=np.zeros(model.n_dof)), ep_q,
                                K, B, T, "euler", integrator="Euler")
    assert np.abs(bare - ref).max() > 1e-4


@pytest.mark.parametrize("name", list(PARITY_CASES))
def test_eulerdamp_matches_mujoco(name):
    """The engine's "eulerdamp" (float64, with armature) against MuJoCo, < 1e-9 rad over 1 s.

    MuJoCo's eulerdamp flag (on by default) makes only *joint* damping (``dof_damping``)
    implicit in its Euler integrator: the exported springs are spatial tendons with
    ``damping`` = B, and their damping stays explicit with the flag on or off
    (test_mujoco_eulerdamp_leaves_tendon_damping_explicit; MuJoCo 4.2). MuJoCo's Euler with
    eulerdamp on against the exported model is therefore the engine's "euler", not its
    "eulerdamp" (checked below). Two comparisons are valid:

    * MuJoCo's Euler with eulerdamp on, each spring's damping moved onto its joint before
      every step (``damping_on_joints``: a joint damping of B J^2, J = dl/dq at the step's
      start posture, the same force -B J^2 qd), which eulerdamp then integrates implicitly;
    * MuJoCo's implicitfast on the exported tendons, which solves (M + h B J^T J) qacc = f,
      velocity-implicit in tendon damping too: J^T J is the engine's diagonal B r^2, every
      spring spanning one joint.

    Measured: 9e-16 rad (arm3) and 6e-11 (humanoid) against both; against MuJoCo's Euler with
    eulerdamp on and the tendons as exported, 6e-3 and 1e-3 (which the engine's "euler"
    matches to 7e-16 and 6e-11)."""
    model, ep_q, K, B, T = PARITY_CASES[name]
    ours, on_joints = engine_and_mujoco(model, ep_q, K, B, T, "eulerdamp", integrator="Euler",
                                        eulerdamp=True, damping_on_joints=True)
    assert np.abs(ours - on_joints).max() < 1e-9, np.abs(ours - on_joints).max()
    _, implicitfast = engine_and_mujoco(model, ep_q, K, B, T, "eulerdamp",
                                        integrator="implicitfast")
    assert np.abs(ours - implicitfast).max() < 1e-9, np.abs(ours - implicitfast).max()
    # MuJoCo's eulerdamp on the tendons as exported: the engine's explicit "euler" again
    explicit, tendons = engine_and_mujoco(model, ep_q, K, B, T, "euler", integrator="Euler",
                                          eulerdamp=True)
    assert np.abs(explicit - tendons).max() < 1e-9
    assert np.abs(ours - tendons).max() > 1e-4


def test_mujoco_eulerdamp_leaves_tendon_damping_explicit():
    """What MuJoCo's eulerdamp does, on one hinge (armature a) with one damped tendon (or joint
    damping instead), one step from a moving state, velocity change against the closed forms
    with f the smooth force (damping included): flag on or off, a damped tendon gives the
    explicit f / (M + a); joint damping b with the flag on f / (M + a + h b); implicitfast
    makes the tendon's damping implicit too, f / (M + a + h B J^2)."""
    import mujoco

    def step(tendon_damping, joint_damping, integrator, eulerdamp):
        xml = f"""<mujoco><option timestep="0.001" integrator="{integrator}"/>
          <worldbody><site name="a" pos="0.1 0 0.05"/>
            <body><joint type="hinge" axis="0 1 0" damping="{joint_damping}" armature="0.01"/>
              <inertial pos="0.2 0 0" mass="0.1" diaginertia="1e-4 1e-4 1e-4"/>
              <site name="b" pos="0.3 0 0"/></body></worldbody>
          <tendon><spatial stiffness="100" damping="{tendon_damping}" springlength="0.2 0.2">
            <site site="a"/><site site="b"/></spatial></tendon></mujoco>"""
        m = mujoco.MjModel.from_xml_string(xml)
        d = mujoco.MjData(m)
        if not eulerdamp:
            m.opt.disableflags |= mujoco.mjtDisableBit.mjDSBL_EULERDAMP
        d.qpos[0], d.qvel[0] = 0.3, 2.0
        mujoco.mj_forward(m, d)
        mass = np.asarray(d.M).ravel()[0]  # armature included
        J = mujoco_ref.tendon_jacobian(m, d)[0, 0]
        f, v0 = d.qfrc_smooth[0], d.qvel[0]
        mujoco.mj_step(m, d)
        return (d.qvel[0] - v0) / m.opt.timestep, f, mass, J, m.opt.timestep

    B, b = 5.0, 0.5
    for eulerdamp in (False, True):
        qacc, f, mass, J, h = step(B, 0.0, "Euler", eulerdamp)
        assert qacc == pytest.approx(f / mass, rel=1e-12)
    qacc, f, mass, J, h = step(B, 0.0, "implicitfast", True)
    assert qacc == pytest.approx(f / (mass + h * B * J * J), rel=1e-12)
    assert abs(f / (mass + h * B * J * J) - f / mass) > 1e-3 * abs(f / mass)  # it differs
    qacc, f, mass, J, h = step(0.0, b, "Euler", True)
    assert qacc == pytest.approx(f / (mass + h * b), rel=1e-12)
    qacc, f, mass, J, h = step(0.0, b, "Euler", False)
    assert qacc == pytest.approx(f / mass, rel=1e-12)


def test_mujoco_reference_refuses_options_it_cannot_honour():
    args = (ARM.q_initial[None], np.zeros((1, 3)), np.full((1, 3), 1e4), np.full((1, 3), 100.0),
            np.full((1, 3), 0.3), np.full((1, 3), 0.3), np.array([10]))
    with pytest.raises(InputError, match="integrator"):
        mujoco_ref.simulate(ARM, *args, steps=1, integrator="implicit")
    with pytest.raises(InputError, match="eulerdamp"):
        mujoco_ref.simulate(ARM, *args, steps=1, integrator="RK4", eulerdamp=True)
    across = replace(ARM, spring_body_a=np.array([-1, -1, 1], dtype=np.int32))  # 2 joints
    with pytest.raises(InputError, match="damping_on_joints"):
        mujoco_ref.simulate(across, *args, steps=1, integrator="Euler", eulerdamp=True,
                            damping_on_joints=True)
