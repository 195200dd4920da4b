"""MJCF export and the MuJoCo reference (warp_ep.models.mjcf, warp_ep.mujoco_ref)."""

from __future__ import annotations

import os

import numpy as np
import pytest

mujoco = pytest.importorskip("mujoco")

from warp_ep import mujoco_ref  # noqa: E402
from warp_ep.errors import InputError, ModelError  # noqa: E402
from warp_ep.models import PRISMATIC, ModelBuilder, get_model, kinematics  # noqa: E402
from warp_ep.models import mjcf  # noqa: E402
from warp_ep.models.kinematics import axis_angle_matrix  # noqa: E402

G = 9.81


# ---- models ---------------------------------------------------------------------------------
def build_slider_pendulum(gravity=(0.0, 0.0, -G)):
    """A vertical slider carrying a 2-DOF pendulum (through a massless frame) plus a separate
    tilted post (centre of mass on its axis, so gravity does not turn it). Bodies are listed so
    that MuJoCo's depth-first order differs from warp_ep's:
    warp_ep [slider, post, frame, pendulum] -> MuJoCo [slider, frame, pendulum, post]."""
    b = ModelBuilder("slider_pendulum", gravity=gravity)
    s = b.add_body("slider", -1, joint_type=PRISMATIC, axis=(0, 0, 1), limits=(-10, 10),
                   mass=2.0, com=(0, 0, 0.05), inertia=(0.02, 0.02, 0.01),
                   capsule=((0, 0, 0), (0, 0, 0.1), 0.03))
    r_post = axis_angle_matrix((1, 0, 0), 0.5)
    post = b.add_body("post", -1, axis=(0, 0, 1), pos=(1.0, 0.0, 0.0), rot=r_post,
                      limits=(-1, 1), mass=0.5, com=(0.0, 0, 0.2),  # on the axis: no swing
                      inertia=[[0.01, 0.001, 0], [0.001, 0.012, 0.0005], [0, 0.0005, 0.004]],
                      capsule=((0, 0, 0), (0, 0, 0.4), 0.02), q_initial=0.2)
    fr = b.add_body("frame", s, axis=(0, 1, 0), pos=(0, 0, -0.05), limits=(-1, 1),
                    q_initial=0.3)  # massless frame of a 2-DOF joint
    r_pend = axis_angle_matrix((0, 0, 1), 0.7)
    pend = b.add_body("pendulum", fr, axis=(1, 0, 0), rot=r_pend, limits=(-1, 1), mass=1.0,
                      com=(0, 0, -0.3), inertia=(0.03, 0.03, 0.002),
                      capsule=((0, 0, 0), (0, 0, -0.6), 0.025), q_initial=-0.4)
    b.add_spring("slide", -1, (0, 0, 20.0), s, (0, 0, 0), 100.0, 5.0)
    b.add_spring("post", -1, np.array([1.0, 0, 0]) + r_post @ [0, -0.3, 0.2], post,
                 (0.1, 0, 0.2), 100.0, 5.0)
    b.add_spring("frame", s, (0.2, 0, -0.05), fr, (0, 0, -0.2), 100.0, 5.0)
    b.add_spring("pendulum", fr, r_pend @ [0, 0.2, 0], pend, (0, 0, -0.2), 100.0, 5.0)
    return b.build(end_effector=("pendulum", (0, 0, -0.6)))


MODELS = {"arm3": lambda: get_model("arm3"), "slider_pendulum": build_slider_pendulum}


@pytest.fixture(scope="module", params=sorted(MODELS))
def any_model(request):
    return MODELS[request.param]()


@pytest.fixture(scope="module")
def arm3():
    return get_model("arm3")


def random_postures(model, n, seed=0):
    rng = np.random.default_rng(seed)
    return rng.uniform(model.joint_lower, model.joint_upper, (n, model.n_dof))


def set_state(mj_model, mj_data, model, q, qd=None):
    qidx = mujoco_ref.qpos_addresses(mj_model, model)
    didx = mujoco_ref.dof_addresses(mj_model, model)
    mj_data.qpos[qidx] = q
    mj_data.qvel[didx] = 0.0 if qd is None else qd
    mujoco.mj_forward(mj_model, mj_data)
    return qidx, didx


def site_pos(mj_model, mj_data, name):
    return mj_data.site_xpos[mujoco.mj_name2id(mj_model, mujoco.mjtObj.mjOBJ_SITE, name)]


def host_jacobian(model, q, h=1e-6):
    """d(spring length)/dq by central differences of the host kinematics, (S, n)."""
    J = np.empty((model.n_springs, model.n_dof))
    for j in range(model.n_dof):
        dq = np.zeros(model.n_dof)
        dq[j] = h
        J[:, j] = (kinematics.spring_lengths(model, q + dq)
                   - kinematics.spring_lengths(model, q - dq)) / (2 * h)
    return J


def host_energy(model, q, qd, h=1e-6):
    """Kinetic + gravitational potential energy from the host kinematics and the model's
    inertial data (body velocities by central differences): independent of MuJoCo."""
    rp, pp = kinematics.body_transforms(model, q + h * qd)
    rm, pm = kinematics.body_transforms(model, q - h * qd)
    r0, _ = kinematics.body_transforms(model, q)
    ke = 0.0
    for i in range(model.n_dof):
        cp = pp[i] + rp[i] @ model.body_com[i]
        cm = pm[i] + rm[i] @ model.body_com[i]
        v = (cp - cm) / (2 * h)
        w_hat = (rp[i] - rm[i]) / (2 * h) @ r0[i].T
        w = np.array([w_hat[2, 1], w_hat[0, 2], w_hat[1, 0]])
        inertia_world = r0[i] @ model.body_inertia[i] @ r0[i].T
        ke += 0.5 * model.body_mass[i] * v @ v + 0.5 * w @ inertia_world @ w
    return ke + float(kinematics.potential_energy(model, q))


# ---- export structure -----------------------------------------------------------------------
def test_arm3_loads_with_names_options_and_no_limits(arm3):
    mj_model, mj_data, qidx = mujoco_ref.load(arm3, dt=2e-3, integrator="RK4")
    assert mj_model.nbody == arm3.n_bodies + 1
    assert mj_model.njnt == mj_model.nq == mj_model.nv == arm3.n_dof
    assert mj_model.ntendon == arm3.n_springs
    assert mj_model.opt.timestep == 2e-3
    assert mj_model.opt.integrator == mujoco.mjtIntegrator.mjINT_RK4
    np.testing.assert_array_equal(mj_model.opt.gravity, arm3.gravity)
    for i, name in enumerate(arm3.body_names):
        j = mujoco.mj_name2id(mj_model, mujoco.mjtObj.mjOBJ_JOINT, name)
        assert j >= 0 and mujoco.mj_name2id(mj_model, mujoco.mjtObj.mjOBJ_BODY, name) >= 0
        assert mj_model.jnt_type[j] == mujoco.mjtJoint.mjJNT_HINGE
        assert not mj_model.jnt_limited[j]  # warp_ep has no joint-limit forces
        np.testing.assert_array_equal(mj_model.jnt_range[j],
                                      [arm3.joint_lower[i], arm3.joint_upper[i]])
    for name in arm3.spring_names:
        assert mujoco.mj_name2id(mj_model, mujoco.mjtObj.mjOBJ_TENDON, name) >= 0
    np.testing.assert_array_equal(mj_model.dof_damping, 0.0)
    np.testing.assert_array_equal(mj_model.dof_armature, 0.0)
    for field in ("jnt_stiffness", "dof_frictionloss", "body_gravcomp", "tendon_armature",
                  "tendon_frictionloss", "tendon_stiffnesspoly", "tendon_dampingpoly",
                  "tendon_springyield"):
        if hasattr(mj_model, field):  # nothing but Eq. 6 acts (newer MuJoCo fields included)
            np.testing.assert_array_equal(getattr(mj_model, field), 0.0, err_msg=field)
    assert not mj_model.tendon_limited.any()
    np.testing.assert_array_equal(mj_model.geom_contype, 0)
    np.testing.assert_array_equal(mj_model.geom_conaffinity, 0)
    # load() starts at q_initial, and the default rest lengths are the lengths there
    np.testing.assert_array_equal(mj_data.qpos[qidx], arm3.q_initial)
    np.testing.assert_allclose(mj_model.tendon_lengthspring[:, 0], mj_data.ten_length, atol=1e-12)
    np.testing.assert_array_equal(mj_model.tendon_lengthspring[:, 0],
                                  mj_model.tendon_lengthspring[:, 1])
    # far outside the joint range MuJoCo adds no constraint force
    set_state(mj_model, mj_data, arm3, arm3.joint_upper + 0.5)
    assert mj_data.nefc == 0


def test_limited_true_enables_mujoco_limits(arm3):
    mj_model, _, _ = mujoco_ref.load(arm3, limited=True)
    assert mj_model.jnt_limited.all()


def test_mass_and_inertia_match(any_model):
    mj_model, _, _ = mujoco_ref.load(any_model)
    for i, bid in enumerate(mujoco_ref.body_ids(mj_model, any_model)):
        np.testing.assert_allclose(mj_model.body_ipos[bid], any_model.body_com[i], atol=1e-15)
        rot = np.empty(9)
        mujoco.mju_quat2Mat(rot, mj_model.body_iquat[bid])
        rot = rot.reshape(3, 3)
        full = rot @ np.diag(mj_model.body_inertia[bid]) @ rot.T
        if any_model.body_mass[i] > 0:
            np.testing.assert_allclose(mj_model.body_mass[bid], any_model.body_mass[i],
                                       rtol=1e-14)
            np.testing.assert_allclose(full, any_model.body_inertia[i], rtol=0, atol=1e-14)
        else:  # massless frame: MuJoCo's placeholder
            assert mj_model.body_mass[bid] == mjcf.MASSLESS_MASS
            np.testing.assert_allclose(full, mjcf.MASSLESS_INERTIA * np.eye(3), atol=1e-20)


def test_qpos_mapping_follows_joint_names():
    model = build_slider_pendulum()
    mj_model, _, qidx = mujoco_ref.load(model)
    order = [mj_model.body(i).name for i in range(1, mj_model.nbody)]
    assert order == ["slider", "frame", "pendulum", "post"]  # depth-first, unlike warp_ep
    np.testing.assert_array_equal(qidx, [0, 3, 1, 2])
    assert mj_model.jnt_type[mujoco.mj_name2id(mj_model, mujoco.mjtObj.mjOBJ_JOINT, "slider")] \
        == mujoco.mjtJoint.mjJNT_SLIDE


def test_kinematics_match_host(any_model):
    model = any_model
    mj_model, mj_data, _ = mujoco_ref.load(model)
    bids = mujoco_ref.body_ids(mj_model, model)
    for q in random_postures(model, 5, seed=1):
        set_state(mj_model, mj_data, model, q)
        rot, pos = kinematics.body_transforms(model, q)
        np.testing.assert_allclose(mj_data.xpos[bids], pos, rtol=0, atol=1e-10)
        np.testing.assert_allclose(mj_data.xmat[bids].reshape(-1, 3, 3), rot, rtol=0, atol=1e-10)
        for s, name in enumerate(model.spring_names):
            for end, body, point in (("a", model.spring_body_a[s], model.spring_point_a[s]),
                                     ("b", model.spring_body_b[s], model.spring_point_b[s])):
                np.testing.assert_allclose(site_pos(mj_model, mj_data, f"{name}_{end}"),
                                           kinematics.point_world(rot, pos, int(body), point),
                                           rtol=0, atol=1e-10)
        tids = mujoco_ref.tendon_ids(mj_model, model)
        np.testing.assert_allclose(mj_data.ten_length[tids], kinematics.spring_lengths(model, q),
                                   rtol=0, atol=1e-10)
        np.testing.assert_allclose(site_pos(mj_model, mj_data, mjcf.END_EFFECTOR_SITE),
                                   kinematics.end_effector(model, q), rtol=0, atol=1e-10)


# ---- dynamics -------------------------------------------------------------------------------
@pytest.mark.parametrize("gravity", [False, True])
def test_energy_conserved_without_springs(arm3, gravity):
    n_s = arm3.n_springs
    mj_model, mj_data, qidx = mujoco_ref.load(arm3, stiffness=np.zeros(n_s),
                                              damping=np.zeros(n_s))
    if not gravity:
        mj_model.opt.gravity[:] = 0.0
    mj_model.opt.enableflags |= mujoco.mjtEnableBit.mjENBL_ENERGY
    q0 = np.array([-0.9, 0.8, 0.3])
    qd0 = np.array([1.5, -2.0, 3.0])
    _, didx = set_state(mj_model, mj_data, arm3, q0, qd0)
    e0 = mj_data.energy.sum()
    # the export's mass, com and inertia give the energy the host data predicts
    host = host_energy(arm3, q0, qd0)
    if not gravity:
        host -= float(kinematics.potential_energy(arm3, q0))
    np.testing.assert_allclose(e0, host, rtol=1e-7)
    if gravity:
        np.testing.assert_allclose(mj_data.energy[0], kinematics.potential_energy(arm3, q0),
                                   rtol=1e-12)
    energies = []
    for _ in range(2000):
        mujoco.mj_step(mj_model, mj_data)
        if mj_data.time >= 0.1 * (len(energies) + 1) - 1e-9:
            mujoco.mj_forward(mj_model, mj_data)
            energies.append(mj_data.energy.sum())
    assert np.ptp(mj_data.qpos[qidx] - q0) > 0.1  # it moved
    np.testing.assert_allclose(energies, e0, rtol=1e-7)


def test_tendon_force_is_eq6(arm3):
    rng = np.random.default_rng(3)
    n_s = arm3.n_springs
    K = rng.uniform(1000, 8000, n_s)
    B = rng.uniform(50, 500, n_s)
    l_r = kinematics.spring_lengths(arm3, arm3.q_initial) * rng.uniform(0.9, 1.1, n_s)
    mj_model, mj_data, _ = mujoco_ref.load(arm3, stiffness=K, damping=B, rest_length=l_r)
    np.testing.assert_array_equal(mj_model.tendon_stiffness, K)
    np.testing.assert_array_equal(mj_model.tendon_damping, B)
    q = np.array([-0.3, 1.2, 0.9])  # far from q_initial: every spring stretched or compressed
    qd = np.array([0.7, -1.1, 2.0])
    _, didx = set_state(mj_model, mj_data, arm3, q, qd)
    tids = mujoco_ref.tendon_ids(mj_model, arm3)
    length = kinematics.spring_lengths(arm3, q)
    J = host_jacobian(arm3, q)
    ldot = J @ qd
    ten_J = mujoco_ref.tendon_jacobian(mj_model, mj_data)[tids][:, didx]
    np.testing.assert_allclose(ten_J, J, rtol=0, atol=1e-8)
    np.testing.assert_allclose(mj_data.ten_velocity[tids], ldot, rtol=0, atol=1e-8)
    tension = K * (length - l_r) + B * ldot  # paper Eq. 6, F > 0 pulls the ends together
    assert np.all(np.abs(length - l_r) > 1e-3)
    expected = -J.T @ tension
    np.testing.assert_allclose(mj_data.qfrc_passive[didx], expected, rtol=1e-7,
                               atol=1e-7 * np.abs(expected).max())
    np.testing.assert_allclose(mj_data.qfrc_passive[didx], -ten_J.T @ tension, rtol=1e-10,
                               atol=1e-10 * np.abs(expected).max())


def test_prismatic_slider_free_falls():
    model = build_slider_pendulum()
    n, S = model.n_dof, model.n_springs
    q0 = np.array([[0.0, 0.2, 0.3, -0.4], [1.0, -0.5, -0.6, 0.8]])
    zero = np.zeros((2, S))
    l_r = np.tile(kinematics.spring_lengths(model, model.q_initial), (2, 1))
    kw = dict(steps=500, record_every=50)
    out = mujoco_ref.simulate(model, q0, np.zeros((2, n)), zero, zero, l_r, l_r,
                              np.ones(2, dtype=int), **kw)
    t = out["t"]
    np.testing.assert_allclose(t, np.arange(11) * 0.05, atol=1e-15)
    assert out["q"].shape == out["qd"].shape == (2, 11, n)
    # the slider (warp_ep dof 0, vertical axis) falls freely; the pendulum keeps its posture
    np.testing.assert_allclose(out["q"][:, :, 0], q0[:, :1] - 0.5 * G * t**2, rtol=0, atol=1e-9)
    np.testing.assert_allclose(out["qd"][:, :, 0], np.broadcast_to(-G * t, (2, 11)), atol=1e-9)
    np.testing.assert_allclose(out["q"][:, :, 1:], np.repeat(q0[:, None, 1:], 11, axis=1),
                               atol=1e-9)
    # no gravity: nothing moves
    still = mujoco_ref.simulate(model, q0, np.zeros((2, n)), zero, zero, l_r, l_r,
                                np.ones(2, dtype=int), gravity=False, **kw)
    np.testing.assert_allclose(still["q"], np.repeat(q0[:, None], 11, axis=1), atol=1e-12)


def test_simulate_ramp_and_per_instance_parameters(arm3, monkeypatch):
    S = arm3.n_springs
    l0 = kinematics.spring_lengths(arm3, arm3.q_initial)
    l_init = np.stack([l0, l0 * 1.01])
    l_ep = np.stack([l0 * 0.95, l0 * 1.05])
    K = np.stack([np.full(S, 5000.0), np.full(S, 7000.0)])
    B = np.stack([np.full(S, 300.0), np.full(S, 100.0)])
    T = np.array([4, 1])
    seen = []
    real_step = mujoco.mj_step

    def spy(m, d):
        seen.append((m.tendon_lengthspring.copy(), m.tendon_stiffness.copy(),
                     m.tendon_damping.copy()))
        real_step(m, d)

    monkeypatch.setattr(mujoco, "mj_step", spy)
    q0 = np.tile(arm3.q_initial, (2, 1))
    out = mujoco_ref.simulate(arm3, q0, np.zeros((2, 3)), K, B, l_init, l_ep, T, steps=6,
                              record_every=2)
    assert len(seen) == 12 and out["q"].shape == (2, 4, 3)
    np.testing.assert_allclose(out["t"], [0.0, 0.002, 0.004, 0.006])
    for b in range(2):
        for k in range(6):
            ls, ks, bs = seen[6 * b + k]
            want = l_init[b] + (l_ep[b] - l_init[b]) * min((k + 1) / T[b], 1.0)
            np.testing.assert_allclose(ls, np.stack([want, want], axis=1), rtol=1e-15)
            np.testing.assert_array_equal(ks, K[b])
            np.testing.assert_array_equal(bs, B[b])
    np.testing.assert_array_equal(out["q"][:, 0], q0)
    assert np.all(np.abs(out["q"][:, -1] - q0) > 0)  # the ramp moved the arm


def test_simulate_rejects_bad_input(arm3):
    S, n = arm3.n_springs, arm3.n_dof
    args = [np.zeros((1, n)), np.zeros((1, n)), np.ones((1, S)), np.ones((1, S)),
            np.ones((1, S)), np.ones((1, S)), np.ones(1, dtype=int)]
    with pytest.raises(InputError, match="T_steps"):
        mujoco_ref.simulate(arm3, *args[:-1], np.zeros(1, dtype=int), steps=1)
    with pytest.raises(InputError, match="K"):
        mujoco_ref.simulate(arm3, args[0], args[1], np.ones((1, S + 1)), *args[3:], steps=1)
    with pytest.raises(InputError, match="record_every"):
        mujoco_ref.simulate(arm3, *args, steps=1, record_every=0)
    with pytest.raises(InputError, match="stiffness"):
        mjcf.to_mjcf(arm3, stiffness=np.ones(S + 1))
    with pytest.raises(InputError, match="integrator"):
        mjcf.to_mjcf(arm3, integrator="rk4")


def test_rollout_matches_mj_step_and_benchmark_runs(arm3):
    q0, qd0 = mujoco_ref.initial_states(arm3, 6, seed=2)
    q, qd = mujoco_ref.rollout_states(arm3, q0, qd0, 40, nthread=2)
    l0 = np.tile(kinematics.spring_lengths(arm3, arm3.q_initial), (6, 1))
    K = np.tile(arm3.spring_stiffness, (6, 1))
    B = np.tile(arm3.spring_damping, (6, 1))
    ref = mujoco_ref.simulate(arm3, q0, qd0, K, B, l0, l0, np.ones(6, dtype=int), steps=40)
    np.testing.assert_allclose(q, ref["q"][:, 1:], rtol=0, atol=1e-12)
    np.testing.assert_allclose(qd, ref["qd"][:, 1:], rtol=0, atol=1e-12)
    rate = mujoco_ref.rollout_benchmark(arm3, batch=16, steps=20, nthread=1)
    assert np.isfinite(rate) and rate > 0


# ---- massless bodies ------------------------------------------------------------------------
def test_massless_leaf_is_rejected():
    b = ModelBuilder("bad")
    p = b.add_body("arm", -1, axis=(0, 1, 0), mass=1.0, com=(0.1, 0, 0),
                   inertia=(1e-3, 1e-3, 1e-3))
    b.add_body("ghost", p, axis=(0, 1, 0), pos=(0.2, 0, 0))
    model = b.build(end_effector=("arm", (0.2, 0, 0)))
    with pytest.raises(ModelError, match="ghost"):
        mjcf.to_mjcf(model)


# ---- files ----------------------------------------------------------------------------------
def test_write_mjcf_is_atomic_and_round_trips(arm3, tmp_path, monkeypatch):
    path = tmp_path / "sub" / "arm3.xml"
    assert mjcf.write_mjcf(arm3, path, dt=5e-4) == str(path)
    text = path.read_text()
    assert text == mjcf.to_mjcf(arm3, dt=5e-4)
    from_file = mujoco.MjModel.from_xml_path(str(path))
    from_text = mujoco.MjModel.from_xml_string(text)
    for field in ("body_mass", "body_pos", "body_quat", "body_inertia", "jnt_axis", "jnt_range",
                  "tendon_stiffness", "tendon_damping", "tendon_lengthspring", "site_pos"):
        np.testing.assert_array_equal(getattr(from_file, field), getattr(from_text, field))
    assert from_file.opt.timestep == 5e-4
    # a failing write leaves the old file untouched and no temp file behind
    def boom(src, dst):
        raise OSError("disk full")

    monkeypatch.setattr(mjcf.os, "replace", boom)
    with pytest.raises(OSError, match="disk full"):
        mjcf.write_mjcf(arm3, path, dt=1e-3)
    monkeypatch.undo()
    assert path.read_text() == text
    assert sorted(os.listdir(path.parent)) == ["arm3.xml"]


def test_ground_export_puts_a_floor_under_the_contact_spheres():
    """export with ground=True: a floor plane and the model's contact spheres, nothing else
    collides; a ball on a vertical slide dropped onto it comes to rest on it in MuJoCo."""
    import mujoco

    from warp_ep.models import PRISMATIC, ModelBuilder
    from warp_ep.models.mjcf import to_mjcf

    b = ModelBuilder("ball")
    b.add_body("z", -1, joint_type=PRISMATIC, axis=(0, 0, 1), mass=1.0, inertia=(1e-3,) * 3,
               limits=(-1, 5), q_initial=0.3, capsule=((0, 0, 0.1), (0, 0, 0.3), 0.02))
    b.add_spring("none", -1, (0.0, 0.0, 10.0), 0, (0.0, 0.0, 0.0), 0.0, 0.0)
    b.add_contact_sphere("ball", 0, (0, 0, 0), 0.05)
    model = b.build(end_effector=("z", (0, 0, 0)), check_springs=False)
    xml = to_mjcf(model, ground=True, integrator="Euler")
    assert 'name="floor"' in xml and 'name="contact_ball"' in xml
    m = mujoco.MjModel.from_xml_string(xml)
    d = mujoco.MjData(m)
    d.qpos[0] = 0.3
    for _ in range(3000):
        mujoco.mj_step(m, d)
    assert abs(d.qpos[0] - 0.05) < 2e-3  # resting on the floor on its contact sphere
    assert abs(d.qvel[0]) < 1e-2
