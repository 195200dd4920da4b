"""The 33-DOF humanoid of Fig. 4 (warp_ep.models.humanoid) and the 14-DOF hand (models.hand)."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from warp_ep.errors import ModelError
from warp_ep.models import (PRISMATIC, anthropometry, check_spring_monotone, get_model,
                            kinematics, model_names)
from warp_ep.models.hand import (FINGERS, build_hand, hand_geometry, hinge_spring_points,
                                 joint_space_inertia)
from warp_ep.models.humanoid import DE_LEVA_TRUNK, build_humanoid, sagittal_leg_angles

H, MASS = 1.75, 70.0
FRAC = anthropometry.LENGTH_FRACTION
DIGITS = ("thumb",) + FINGERS
FIXED_ORDER = (
    ["r_hip", "r_knee", "r_ankle", "l_hip", "l_knee", "l_ankle", "torso",
     "r_shoulder_flex", "r_shoulder_abd", "r_shoulder_rot", "r_elbow", "r_wrist_flex",
     "r_wrist_dev", "r_thumb_mcp", "r_thumb_ip"]
    + [f"r_{f}_{j}" for f in FINGERS for j in ("mcp", "pip", "dip")]
    + ["l_shoulder_flex", "l_shoulder_abd", "l_shoulder_rot", "l_elbow", "l_wrist_flex",
       "l_wrist_dev"])
MASSLESS = {f"{s}_{j}" for s in "rl" for j in ("shoulder_flex", "shoulder_abd", "wrist_flex")}


@pytest.fixture(scope="module")
def humanoid():
    return get_model("humanoid")


@pytest.fixture(scope="module")
def walk():
    return get_model("humanoid-walk")


@pytest.fixture(scope="module")
def hand():
    return get_model("hand")


def world(model, q, body, point=(0.0, 0.0, 0.0)):
    rot, pos = kinematics.body_transforms(model, q)
    return kinematics.point_world(rot, pos, model.dof_index(body), np.asarray(point, float))


def without_contacts(model):
    """The same multibody system with no contact spheres (the MuJoCo export has contacts off),
    so that the parity tests compare the articulated dynamics and springs only."""
    return replace(model, contact_body=np.zeros(0, dtype=np.int32),
                   contact_point=np.zeros((0, 3)), contact_radius=np.zeros(0), contact_names=())


# ---- structure -------------------------------------------------------------------------------
def test_models_are_registered():
    assert {"humanoid", "humanoid-walk", "hand"} <= set(model_names())
    assert get_model("humanoid-walk", height=1.6).meta["height_m"] == 1.6


def test_humanoid_has_33_dof_and_one_spring_each(humanoid, walk):
    assert list(humanoid.body_names) == FIXED_ORDER
    assert humanoid.n_dof == 33 and humanoid.n_springs == 33
    assert sorted(humanoid.spring_dof.tolist()) == list(range(33))
    assert list(humanoid.spring_names) == [humanoid.body_names[j] for j in humanoid.spring_dof]
    # the paper's split: legs 3 x 2, arms 6 x 2, torso 1, one 14-DOF hand
    parts = [n.split("_")[1] if "_" in n else n for n in humanoid.body_names]
    assert sum(p in ("hip", "knee", "ankle") for p in parts) == 6
    assert sum(p in ("shoulder", "elbow", "wrist") for p in parts) == 12
    assert sum(p in DIGITS for p in parts) == 14
    assert parts.count("torso") == 1
    names = humanoid.body_names
    assert sum(n.startswith("r_thumb") for n in names) == 2
    assert walk.n_dof == 36 and walk.n_springs == 33
    assert list(walk.body_names) == ["base_x", "base_z", "pelvis"] + FIXED_ORDER
    assert walk.joint_type[0] == PRISMATIC and walk.joint_type[1] == PRISMATIC
    assert sorted(walk.spring_dof.tolist()) == list(range(3, 36))  # none on the base


def test_every_spring_spans_one_joint_between_its_two_bodies(humanoid, walk, hand):
    for model in (humanoid, walk, hand):
        for s in range(model.n_springs):
            child = int(model.spring_body_b[s])
            assert model.spring_dof[s] == child
            assert model.spring_body_a[s] == model.parent[child]
        check_spring_monotone(model)  # also run by build(); explicit here


def test_massless_frames_and_geometry(humanoid, walk):
    assert {n for n, m in zip(humanoid.body_names, humanoid.body_mass) if m == 0} == MASSLESS
    assert {n for n, m in zip(walk.body_names, walk.body_mass) if m == 0} == \
        MASSLESS | {"base_x", "base_z"}
    for model in (humanoid, walk):
        np.testing.assert_array_equal(model.capsule_radius > 0, model.body_mass > 0)
        for i in np.flatnonzero(model.body_mass > 0):  # physical inertias (MuJoCo checks too)
            w = np.linalg.eigvalsh(model.body_inertia[i])
            assert w.min() > 0 and 2 * w.max() <= w.sum() + 1e-15, model.body_names[i]


def test_hand_alone_structure(hand):
    assert hand.n_dof == 15 and hand.n_springs == 15  # wrist flexion + the 14-DOF hand
    assert hand.body_names[0] == "wrist_flex" and hand.parent[0] == -1
    palmless = build_hand(wrist=False)
    assert palmless.n_dof == 14 and palmless.n_springs == 14
    assert all(palmless.parent[palmless.dof_index(f"{d}_mcp")] == -1 for d in DIGITS)
    assert sorted(hand.contact_names) == sorted(f"{d}_tip" for d in DIGITS)


# ---- anthropometry ---------------------------------------------------------------------------
@pytest.mark.parametrize("height, mass, sex", [(1.75, 70.0, "male"), (1.62, 55.0, "female"),
                                               (1.92, 96.0, "male")])
def test_total_mass_is_the_body_mass(height, mass, sex):
    walk = build_humanoid("planar", height, mass, sex)
    fixed = build_humanoid("fixed", height, mass, sex)
    assert walk.total_mass == pytest.approx(mass, rel=5e-3)
    pelvis_pct = DE_LEVA_TRUNK[sex]["lower"][0]
    assert fixed.meta["base_mass_kg"] == pytest.approx(mass * pelvis_pct / 100)
    assert walk.body_mass[walk.dof_index("pelvis")] == pytest.approx(mass * pelvis_pct / 100)
    assert fixed.total_mass + fixed.meta["base_mass_kg"] == pytest.approx(mass, rel=5e-3)
    # torso = de Leva middle + upper trunk + head
    torso_pct = DE_LEVA_TRUNK[sex]["middle"][0] + DE_LEVA_TRUNK[sex]["upper"][0] \
        + anthropometry.segment("head", height, mass, sex, length=0.2).mass / mass * 100
    assert walk.body_mass[walk.dof_index("torso")] == pytest.approx(mass * torso_pct / 100)
    hand = build_hand(height, mass, sex)
    hand_mass = anthropometry.segment("hand", height, mass, sex).mass
    assert hand.total_mass == pytest.approx(hand_mass, rel=1e-12)


def test_segment_lengths_and_heights(walk):
    q0 = walk.q_initial
    def dist(a, b, pa=(0, 0, 0), pb=(0, 0, 0)):
        return np.linalg.norm(world(walk, q0, a, pa) - world(walk, q0, b, pb))
    for s in "rl":
        assert dist(f"{s}_hip", f"{s}_knee") == pytest.approx(FRAC["thigh"] * H)
        assert dist(f"{s}_knee", f"{s}_ankle") == pytest.approx(FRAC["shank"] * H)
        assert dist(f"{s}_shoulder_rot", f"{s}_elbow") == pytest.approx(FRAC["upper_arm"] * H)
        assert dist(f"{s}_elbow", f"{s}_wrist_flex") == pytest.approx(FRAC["forearm"] * H)
        assert world(walk, q0, f"{s}_hip")[2] == pytest.approx(FRAC["hip_height"] * H)
        assert world(walk, q0, f"{s}_ankle")[2] == pytest.approx(FRAC["ankle_height"] * H)
        assert world(walk, q0, f"{s}_shoulder_flex")[2] == \
            pytest.approx(FRAC["shoulder_height"] * H)
        heel, toe = (walk.contact_names.index(f"{s}_{c}") for c in ("heel", "toe"))
        foot = (walk.contact_point[toe][0] + walk.contact_radius[toe]) \
            - (walk.contact_point[heel][0] - walk.contact_radius[heel])
        assert foot == pytest.approx(FRAC["foot"] * H)
    assert dist("r_shoulder_flex", "l_shoulder_flex") == pytest.approx(FRAC["shoulder_width"] * H)
    # the hand: wrist to the tip of the (straight) middle finger
    tip = walk.meta["fingertips"]["middle"]
    assert dist("r_wrist_dev", tip["body"], pb=tip["point"]) == pytest.approx(FRAC["hand"] * H)
    # whole-body centre of mass of upright standing: about 0.55-0.57 H, on the mid-plane (the
    # right palm's centre of mass is placed so that palm + fingers = the left rigid hand)
    com = kinematics.centre_of_mass(walk, q0)
    assert 0.55 * H < com[2] < 0.58 * H and abs(com[0]) < 0.01
    assert abs(com[1]) < 1e-12


def test_left_and_right_are_mirror_images(walk):
    q0 = walk.q_initial
    mirror = np.array([1.0, -1.0, 1.0])
    for joint in ("hip", "knee", "ankle", "shoulder_rot", "elbow"):
        r, l = walk.dof_index(f"r_{joint}"), walk.dof_index(f"l_{joint}")
        assert walk.body_mass[r] == walk.body_mass[l]
        np.testing.assert_allclose(world(walk, q0, f"r_{joint}", walk.body_com[r]) * mirror,
                                   world(walk, q0, f"l_{joint}", walk.body_com[l]), atol=1e-12)
        np.testing.assert_allclose(walk.joint_lower[r], walk.joint_lower[l])
        np.testing.assert_allclose(walk.joint_upper[r], walk.joint_upper[l])
    def arm_mass(side):
        return sum(m for n, m in zip(walk.body_names, walk.body_mass)
                   if n.startswith(side) and n.split("_")[1] not in ("hip", "knee", "ankle"))
    assert arm_mass("r_") == pytest.approx(arm_mass("l_"), rel=1e-12)
    leg = [walk.body_mass[walk.dof_index(f"r_{j}")] for j in ("hip", "knee", "ankle")]
    assert sum(leg) == pytest.approx(MASS * (14.16 + 4.33 + 1.37) / 100)


def test_soles_touch_the_ground_standing(walk, humanoid):
    for model in (walk, humanoid):
        rot, pos = kinematics.body_transforms(model, model.q_initial)
        for c, name in enumerate(model.contact_names):
            if name.endswith(("heel", "toe")):
                centre = kinematics.point_world(rot, pos, int(model.contact_body[c]),
                                                model.contact_point[c])
                assert abs(centre[2] - model.contact_radius[c]) < 1e-3, name
    assert sorted(walk.meta["feet"]["r"]) == ["r_heel", "r_toe"]


def test_contact_spheres(humanoid, walk):
    feet = {"r_heel", "r_toe", "l_heel", "l_toe"}
    assert set(humanoid.contact_names) == feet | {f"r_{d}_tip" for d in DIGITS}
    assert set(walk.contact_names) == feet  # no fingertips on the walker (see the builder)
    assert set(build_humanoid("planar", finger_contacts=True).contact_names) == \
        set(humanoid.contact_names)
    for model in (humanoid, walk):
        for c, name in enumerate(model.contact_names):
            body = model.body_names[model.contact_body[c]]
            assert body == {"heel": f"{name[0]}_ankle", "toe": f"{name[0]}_ankle"}.get(
                name.split("_")[-1], f"{name[:-4]}_{'ip' if 'thumb' in name else 'dip'}")


def test_fingertips_are_where_the_phalanx_lengths_say(hand, humanoid):
    geom = hand_geometry(H, MASS)
    L = FRAC["hand"] * H
    q0 = hand.q_initial
    for d in geom.digits:
        fr = anthropometry.PHALANX_FRACTION[d.name]
        reach = sum(f for f in fr[1:] if f is not None) * L
        tip = hand.meta["fingertips"][d.name]
        first = world(hand, q0, f"{d.name}_mcp")
        np.testing.assert_allclose(first, d.base, atol=1e-12)
        np.testing.assert_allclose(world(hand, q0, tip["body"], tip["point"]),
                                   d.base + reach * d.rot[:, 0], atol=1e-12)
        # the contact sphere's far side is the fingertip
        c = hand.contact_names.index(f"{d.name}_tip")
        assert hand.contact_point[c][0] + hand.contact_radius[c] == \
            pytest.approx(tip["point"][0])
        if d.name != "thumb":  # MCP = carpal row (wrist-MET3 less the 3rd metacarpal) + own MC
            carpal = anthropometry.hand_met3_length(L) \
                - anthropometry.PHALANX_FRACTION["middle"][0] * L
            assert d.base[0] == pytest.approx(carpal + fr[0] * L)
    # middle fingertip = hand length straight ahead of the wrist; the end effector is the index
    tip = hand.meta["fingertips"]["middle"]
    np.testing.assert_allclose(world(hand, q0, tip["body"], tip["point"]), [L, 0, 0],
                               atol=1e-12)
    np.testing.assert_allclose(kinematics.end_effector(hand, q0),
                               world(hand, q0, "index_dip", hand.end_effector_point))
    # the humanoid's right hand carries the same fingers
    for d in DIGITS:
        i, j = hand.dof_index(f"{d}_mcp"), humanoid.dof_index(f"r_{d}_mcp")
        assert hand.body_mass[i] == humanoid.body_mass[j]
    assert humanoid.body_names[humanoid.end_effector_body] == "r_index_dip"


def test_phalanx_masses_are_cylinders_of_finger_density():
    geom = hand_geometry(H, MASS)
    for d in geom.digits:
        for r, ln, m in zip(d.radii, d.lengths, d.masses):
            assert 0.0065 <= r <= 0.0115
            assert m == pytest.approx(anthropometry.FINGER_DENSITY * np.pi * r * r * ln)
    assert geom.palm_mass + geom.phalanx_mass == pytest.approx(geom.mass)


# ---- conventions -----------------------------------------------------------------------------
def test_sign_conventions(walk):
    q0 = walk.q_initial

    def moved(joint, body, point=(0.0, 0.0, 0.0), q=None, dq=0.2):
        q = q0.copy() if q is None else q.copy()
        before = world(walk, q, body, point)
        q[walk.dof_index(joint)] += dq
        return world(walk, q, body, point) - before

    assert moved("r_hip", "r_knee")[0] > 0.05  # hip flexion: knee forward
    assert moved("r_knee", "r_ankle")[0] < -0.05  # knee flexion: foot back
    assert moved("l_ankle", "l_ankle", (0.2, 0, 0))[2] > 0.03  # dorsiflexion: toes up
    assert moved("torso", "r_shoulder_flex")[0] > 0.05  # forward lean
    assert moved("pelvis", "torso")[0] > 0.0  # pelvis pitch: forward tilt
    assert moved("r_shoulder_flex", "r_elbow")[0] > 0.05  # arm forward
    assert moved("r_shoulder_abd", "r_elbow")[1] < -0.05  # right arm out to the right
    assert moved("l_shoulder_abd", "l_elbow")[1] > 0.05  # left arm out to the left
    bent = q0.copy()
    bent[walk.dof_index("r_elbow")] = bent[walk.dof_index("l_elbow")] = np.pi / 2
    assert moved("r_shoulder_rot", "r_wrist_flex", q=bent)[1] > 0.03  # internal: medial
    assert moved("l_shoulder_rot", "l_wrist_flex", q=bent)[1] < -0.03
    assert moved("r_elbow", "r_wrist_flex")[0] > 0.03
    tip = (walk.meta["fingertips"]["index"]["body"], walk.meta["fingertips"]["index"]["point"])
    assert moved("r_wrist_flex", *tip)[1] > 0.02  # towards the palm (which faces the thigh)
    assert moved("r_wrist_dev", *tip)[0] > 0.02  # radial: towards the thumb (forward)
    assert moved("r_index_mcp", *tip)[1] > 0.01  # finger flexion: into the palm
    assert moved("r_thumb_mcp", "r_thumb_ip", (0.03, 0, 0))[0] < -0.005  # across the palm


def test_sagittal_leg_angles_are_the_joint_angles_in_degrees(walk):
    rng = np.random.default_rng(0)
    q = walk.q_initial + rng.uniform(-0.3, 0.3, (4, 5, walk.n_dof))
    for side in "rl":
        angles = sagittal_leg_angles(walk, q, side)
        assert angles.shape == (4, 5, 3)
        idx = [walk.dof_index(f"{side}_{j}") for j in ("hip", "knee", "ankle")]
        np.testing.assert_allclose(angles, np.degrees(q[..., idx]))
    # a flexed knee and hip and a dorsiflexed ankle give positive angles, as the gait norms
    q1 = walk.q_initial.copy()
    q1[walk.dof_index("r_hip")], q1[walk.dof_index("r_knee")] = 0.5, 1.0
    q1[walk.dof_index("r_ankle")] = 0.2
    hip, knee, ankle = sagittal_leg_angles(walk, q1)
    assert hip == pytest.approx(28.6479, abs=1e-3) and knee > 0 and ankle > 0
    # geometric check: the knee angle is the angle between thigh and shank
    thigh = world(walk, q1, "r_knee") - world(walk, q1, "r_hip")
    shank = world(walk, q1, "r_ankle") - world(walk, q1, "r_knee")
    cosine = thigh @ shank / np.linalg.norm(thigh) / np.linalg.norm(shank)
    assert np.degrees(np.arccos(cosine)) == pytest.approx(knee)


def test_limits_fit_one_monotone_spring(humanoid):
    widths = np.degrees(humanoid.joint_upper - humanoid.joint_lower)
    assert widths.max() <= 170.0 + 1e-9
    lim = humanoid.meta["joint_limits_deg"]
    assert lim["hip"] == (-30.0, 120.0) and lim["knee"] == (0.0, 140.0)
    assert lim["elbow"] == (0.0, 145.0) and lim["wrist_flex"] == (-70.0, 80.0)
    # narrowed: flexion for the 170-degree window, abduction away from the gimbal lock at 90
    assert lim["shoulder_flex"] == (-30.0, 130.0) and lim["shoulder_abd"][1] < 90.0
    with pytest.raises(ModelError, match="narrow the limits"):
        hinge_spring_points(np.zeros(3), np.eye(3), (0, 1, 0), (-np.pi / 3, np.pi * 2 / 3),
                            (0, 0, 0.1), (0, 0, -0.1))
    # every spring keeps a moment arm at both ends of its joint's range
    for s in range(humanoid.n_springs):
        j = int(humanoid.spring_dof[s])
        for end in (humanoid.joint_lower[j], humanoid.joint_upper[j]):
            q = humanoid.q_initial.copy()
            q[j] = end
            qp, qm = q.copy(), q.copy()
            qp[j] += 1e-6
            qm[j] -= 1e-6
            arm = (kinematics.spring_lengths(humanoid, qp)[s]
                   - kinematics.spring_lengths(humanoid, qm)[s]) / 2e-6
            assert abs(arm) > 1e-4, humanoid.spring_names[s]


def test_stiffness_and_damping_overrides():
    model = build_hand(stiffness=123.0, damping={"index_dip": 0.5})
    assert np.all(model.spring_stiffness == 123.0)
    assert model.spring_damping[model.spring_names.index("index_dip")] == 0.5
    with pytest.raises(ModelError, match="unknown spring"):
        build_humanoid(stiffness={"neck": 1.0})


def test_default_springs_are_stable_at_1_ms(humanoid, hand):
    """Fastest linearised mode of the default springs at q = 0 (eigenvalues of the state
    matrix [[0, I], [-M^-1 K_q, -M^-1 B_q]]) stays well inside RK4's and semi-implicit Euler's
    stability region at dt = 1 ms."""
    for model in (humanoid, hand):
        M = joint_space_inertia(model)
        J = np.zeros((model.n_springs, model.n_dof))
        for j in range(model.n_dof):
            qp, qm = model.q_initial.copy(), model.q_initial.copy()
            qp[j] += 1e-6
            qm[j] -= 1e-6
            J[:, j] = (kinematics.spring_lengths(model, qp)
                       - kinematics.spring_lengths(model, qm)) / 2e-6
        Kq = J.T @ np.diag(model.spring_stiffness) @ J
        Bq = J.T @ np.diag(model.spring_damping) @ J
        n = model.n_dof
        A = np.block([[np.zeros((n, n)), np.eye(n)],
                      [-np.linalg.solve(M, Kq), -np.linalg.solve(M, Bq)]])
        assert np.abs(np.linalg.eigvals(A)).max() * 1e-3 < 1.0


# ---- MuJoCo ----------------------------------------------------------------------------------
def test_exported_mjcf_loads_in_mujoco(humanoid, walk, hand):
    mujoco = pytest.importorskip("mujoco")
    from warp_ep import mujoco_ref
    from warp_ep.models.mjcf import MASSLESS_MASS

    for model in (humanoid, walk, hand):
        mj, data, qidx = mujoco_ref.load(model)
        assert mj.nq == model.n_dof and mj.ntendon == model.n_springs
        placeholders = int(np.sum(model.body_mass == 0)) * MASSLESS_MASS
        assert sum(mj.body_mass) - placeholders == pytest.approx(model.total_mass, rel=1e-9)
        tids = mujoco_ref.tendon_ids(mj, model)
        np.testing.assert_allclose(data.ten_length[tids],
                                   kinematics.spring_lengths(model, model.q_initial),
                                   atol=1e-12)
        M = np.zeros((mj.nv, mj.nv))
        try:  # MuJoCo 4: (model, data, dst); MuJoCo 3: (model, dst, qM)
            mujoco.mj_fullM(mj, data, M)
        except TypeError:
            mujoco.mj_fullM(mj, M, data.qM)
        np.testing.assert_allclose(M[np.ix_(qidx, qidx)], joint_space_inertia(model),
                                   atol=1e-8)


def _random_eps(model, N, seed):
    rng = np.random.default_rng(seed)
    lo, hi = model.joint_lower, model.joint_upper
    ep = lo + (hi - lo) * rng.uniform(0.2, 0.8, (N, model.n_dof))
    ep[:, model.joint_type == PRISMATIC] = 0.0
    K = model.spring_stiffness * rng.uniform(0.5, 2.0, (N, model.n_springs))
    B = model.spring_damping * rng.uniform(0.5, 2.0, (N, model.n_springs))
    T = rng.integers(150, 600, size=N)
    return ep, K, B, T


@pytest.mark.parametrize("name", ["humanoid", "hand", "humanoid-walk"])
def test_matches_mujoco_rk4(name):
    pytest.importorskip("mujoco")
    from warp_ep import mujoco_ref
    from warp_ep.batch import Batch, rest_lengths, simulate

    model = without_contacts(get_model(name))
    N = 3
    ep, K, B, T = _random_eps(model, N, seed={"humanoid": 1, "hand": 2}.get(name, 3))
    batch = Batch.build(model, ep, stiffness=K, damping=B, ramp_steps=T)
    ours = simulate(batch, duration=1.0, dt=1e-3, integrator="rk4", precision="float64",
                    record_every=10)
    l_init = rest_lengths(model, batch.q_initial, K)
    l_ep = rest_lengths(model, ep, K)
    ref = mujoco_ref.simulate(model, batch.q_initial, batch.qd_initial, K, B, l_init, l_ep, T,
                              steps=1000, dt=1e-3, integrator="RK4", record_every=10)
    assert np.all(np.isfinite(ref["q"]))
    assert np.abs(ref["q"][:, -1] - ref["q"][:, 0]).max() > 0.5  # it really moved
    err = np.abs(ours.q - ref["q"]).max()
    assert err < 1e-5, err


def test_reaches_settle_at_their_eps_without_flipping(humanoid):
    """Right-arm reaches with torso lean and finger motion, default K and B, the default
    integrator: every joint ends near its EP (the hold rest lengths balance gravity there). With
    springs between segment midpoints the straight elbow and fingers have almost no stiffness
    and the swing flips them past their dead poses (15 of 40 elbows in such a test)."""
    from warp_ep.batch import Batch, simulate

    model = without_contacts(humanoid)
    N = 24
    rng = np.random.default_rng(5)
    lo, hi = model.joint_lower, model.joint_upper
    ep = np.zeros((N, model.n_dof))
    for name, a, b in (("r_shoulder_flex", 30, 100), ("r_shoulder_abd", -20, 40),
                       ("r_shoulder_rot", -40, 40), ("r_elbow", 20, 100),
                       ("r_wrist_flex", -20, 30), ("r_wrist_dev", -10, 10), ("torso", 0, 30)):
        ep[:, model.dof_index(name)] = np.radians(rng.uniform(a, b, N))
    for i, name in enumerate(model.body_names):
        if name.startswith("r_") and name.split("_")[1] in DIGITS:
            ep[:, i] = lo[i] + (hi[i] - lo[i]) * rng.uniform(0.0, 0.6, N)
    T = rng.integers(300, 800, N)
    traj = simulate(Batch.build(model, ep, ramp_steps=T), duration=2.5, dt=1e-3,
                    record_every=50)
    assert np.all(np.isfinite(traj.q))
    assert np.degrees(np.abs(traj.q[:, -1] - ep)).max() < 5.0  # a flip ends > 90 deg away
    assert np.degrees(np.abs(ep[:, model.dof_index("r_elbow")])).min() > 19.0  # it moved
