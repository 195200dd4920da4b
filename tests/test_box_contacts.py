"""Body capsules against static boxes (kernels/box_contacts.py, warp_ep/boxes.py): the
segment-box geometry against brute-force sampling, the friction cone, a capsule dropped on a
box top, stick and slip under tilted gravity, reaches into a box stopped at its surface, and
batch independence."""

import numpy as np
import pytest
import warp as wp

from warp_ep import simulator as sim
from warp_ep.batch import Batch, simulate
from warp_ep.boxes import BoxContactLaw, SolidBox
from warp_ep.errors import InputError
from warp_ep.models import PRISMATIC, ModelBuilder, get_model
from warp_ep.scene import Scene

G = 9.81
K64 = sim.kernels("float64")
vec3d = K64.types.vec3
bc = K64.box_contacts
oc = K64.object_contacts
RADIUS, SPREAD = 0.05, 0.5  # the capsule of the geometry test, the default spread


# ---- the geometry and the law, one call at a time ---------------------------------------
@wp.kernel(enable_backward=False, module="test_box_contacts")
def interval_kernel(a: wp.array(dtype=vec3d), b: wp.array(dtype=vec3d),
                    center: wp.array(dtype=vec3d), half: wp.array(dtype=vec3d),
                    t_out: wp.array(dtype=wp.float64), dist: wp.array(dtype=wp.float64),
                    normal: wp.array(dtype=vec3d), surface: wp.array(dtype=vec3d)):
    """Both ends of the contact interval (rows 2 i and 2 i + 1) and the box geometry there."""
    i = wp.tid()
    tl, tr, deepest = bc.segment_box_interval(a[i], b[i], center[i], half[i],
                                              wp.float64(RADIUS), wp.float64(SPREAD))
    for end in range(2):
        t = tl
        if end == 1:
            t = tr
        d, n, s = bc.point_box(a[i] + t * (b[i] - a[i]), center[i], half[i])
        t_out[2 * i + end] = t
        dist[2 * i + end] = d
        normal[2 * i + end] = n
        surface[2 * i + end] = s


@wp.kernel(enable_backward=False, module="test_box_contacts")
def box_law_kernel(a: wp.array(dtype=vec3d), b: wp.array(dtype=vec3d),
                   center: wp.array(dtype=vec3d), half: wp.array(dtype=vec3d),
                   v_rel: wp.array(dtype=vec3d), stretch: wp.array(dtype=vec3d),
                   mu: wp.array(dtype=wp.float64), force: wp.array(dtype=vec3d),
                   f_n: wp.array(dtype=wp.float64), normal: wp.array(dtype=vec3d)):
    """The law at the interval's left end of a capsule of radius 2 cm."""
    i = wp.tid()
    if bc.may_touch(a[i], b[i], wp.float64(0.02), center[i], half[i]):
        tl, tr, deepest = bc.segment_box_interval(a[i], b[i], center[i], half[i],
                                                  wp.float64(0.02), wp.float64(SPREAD))
        d, n, p = bc.point_box(a[i] + tl * (b[i] - a[i]), center[i], half[i])
        delta = wp.float64(0.02) - d
        if delta > wp.float64(0.0):
            f, fn, s = oc.contact_law(delta, n, v_rel[i], stretch[i], wp.float64(3e5),
                                      wp.float64(2.0), mu[i], wp.float64(5e3),
                                      wp.float64(3.0))
            force[i] = f
            f_n[i] = fn
            normal[i] = n


def launch(kernel, inputs, outputs):
    arrays = [wp.array(np.ascontiguousarray(a), dtype=t) for a, t in inputs]
    outs = [wp.zeros(shape, dtype=t) for shape, t in outputs]
    wp.launch(kernel, dim=len(inputs[0][0]), inputs=arrays + outs)
    return [o.numpy() for o in outs]


def oracle_signed_distance(x, center, half):
    """Independent of the kernel's formula: outside, the distance to the clamped point;
    inside, minus the distance to the nearest of the six face planes."""
    lo, hi = center - half, center + half
    outside = np.linalg.norm(x - np.clip(x, lo, hi), axis=-1)
    depth = np.minimum(x - lo, hi - x).min(axis=-1)
    return np.where(depth >= 0, -depth, outside)


def random_cases(rng, n):
    center = rng.uniform(-0.1, 0.1, (n, 3))
    half = rng.uniform(0.01, 0.15, (n, 3))
    a = center + rng.uniform(-1, 1, (n, 3)) * (half + 0.1)
    b = a + rng.normal(scale=0.15, size=(n, 3))
    return a, b, center, half


def test_segment_box_distance_matches_brute_force_sampling():
    rng = np.random.default_rng(11)
    n = 400
    a, b, center, half = random_cases(rng, n)
    # a few segments parallel to a face, half over the box: the plateau case
    a[:20] = center[:20] + np.array([-0.2, 0.0, 0.0]) + [0, 0, 1] * (half[:20] + 0.01)
    b[:20] = a[:20] + np.array([0.2, 0.0, 0.0])
    t, dist, normal, surface = launch(
        interval_kernel, [(a, vec3d), (b, vec3d), (center, vec3d), (half, vec3d)],
        [(2 * n, wp.float64), (2 * n, wp.float64), (2 * n, vec3d), (2 * n, vec3d)])
    samples = np.linspace(0.0, 1.0, 20001)
    axis = a[:, None, :] + samples[None, :, None] * (b - a)[:, None, :]
    brute = oracle_signed_distance(axis, center[:, None], half[:, None]).min(axis=1)
    length = np.linalg.norm(b - a, axis=1)
    inside = brute < 0
    assert inside.sum() > 40 and (~inside).sum() > 40  # both cases drawn
    rows = np.repeat(np.arange(n), 2)  # each segment's two interval ends
    # the ends are points of the segment, no better than the true minimum, and where the capsule
    # touches they penetrate at least (1 - spread) of the deepest point (plus the golden
    # search's last bracket, 2e-7 of the segment); apart, both are the nearest point. The
    # sampling finds the minimum to within one sample step (sd is 1-Lipschitz).
    chosen = a[rows] + t[:, None] * (b - a)[rows]
    np.testing.assert_allclose(dist, oracle_signed_distance(chosen, center[rows], half[rows]),
                               atol=1e-12)
    band = SPREAD * np.maximum(RADIUS - brute, 0.0)[rows]
    assert np.all(dist <= brute[rows] + band + 2e-7 * length[rows]), np.max(dist - brute[rows])
    assert np.all(dist >= brute[rows] - length[rows] / 20000 - 1e-12)
    assert np.all(t[0::2] <= t[1::2])
    apart = brute > RADIUS
    assert apart.sum() > 40
    np.testing.assert_array_equal(t[0::2][apart], t[1::2][apart])
    # unit outward normal, surface point on the box surface along it
    np.testing.assert_allclose(np.linalg.norm(normal, axis=1), 1.0, atol=1e-12)
    np.testing.assert_allclose(surface + dist[:, None] * normal, chosen, atol=1e-12)
    np.testing.assert_allclose(oracle_signed_distance(surface, center[rows], half[rows]), 0.0,
                               atol=1e-12)
    # the plateau: the interval is the part of the segment over the box top, and past its edge
    # to where the distance is 1 cm + spread (R - 1 cm), at height 1 cm over it
    level = 0.01 + SPREAD * (RADIUS - 0.01)
    past = np.sqrt(level ** 2 - 0.01 ** 2)
    first = np.clip((center[:20, 0] - half[:20, 0] - past - a[:20, 0]) / 0.2, 0, 1)
    last = np.clip((center[:20, 0] + half[:20, 0] + past - a[:20, 0]) / 0.2, 0, 1)
    np.testing.assert_allclose(t[0:40:2], first, atol=1e-5)
    np.testing.assert_allclose(t[1:40:2], last, atol=1e-5)
    np.testing.assert_allclose(normal[1:40:2], np.tile([0, 0, 1.0], (20, 1)), atol=1e-12)



def test_box_friction_force_stays_inside_the_cone():
    rng = np.random.default_rng(4)
    n = 2000
    a, b, center, half = random_cases(rng, n)
    v_rel = rng.normal(scale=3.0, size=(n, 3))
    stretch = rng.normal(scale=0.1, size=(n, 3))
    mu = rng.uniform(0.1, 1.5, n)
    force, f_n, normal = launch(
        box_law_kernel, [(a, vec3d), (b, vec3d), (center, vec3d), (half, vec3d),
                         (v_rel, vec3d), (stretch, vec3d), (mu, wp.float64)],
        [(n, vec3d), (n, wp.float64), (n, vec3d)])
    touching = np.linalg.norm(normal, axis=1) > 0
    assert touching.sum() > 200
    along = np.einsum("ij,ij->i", force, normal)
    np.testing.assert_allclose(along[touching], f_n[touching], rtol=1e-12, atol=1e-12)
    tangential = force - along[:, None] * normal
    size = np.linalg.norm(tangential, axis=1)
    assert (f_n >= 0).all()
    assert (size <= mu * f_n * (1 + 1e-12) + 1e-12).all()
    on_cone = touching & (size > mu * f_n * (1 - 1e-9)) & (f_n > 0)
    assert 0.1 * touching.sum() < on_cone.sum() < 0.9 * touching.sum()


# ---- a capsule on a box top -----------------------------------------------------------------
TOP = 0.5  # m, height of the box top
BOX = SolidBox(center=(0.0, 0.0, TOP - 0.1), half_extents=(0.3, 0.3, 0.1), friction=0.5)
CAPSULE = dict(half_length=0.1, radius=0.02, mass=1.0)


def planar_capsule(gravity=(0.0, 0.0, -G)):
    """A capsule along body x, free in the x-z plane (slide x, slide z, pitch about -y)."""
    b = ModelBuilder("capsule", gravity=gravity)
    b.add_body("x", -1, joint_type=PRISMATIC, axis=(1, 0, 0), limits=(-10, 10))
    b.add_body("z", 0, joint_type=PRISMATIC, axis=(0, 0, 1), limits=(-10, 10))
    L, r, m = CAPSULE["half_length"], CAPSULE["radius"], CAPSULE["mass"]
    b.add_body("pitch", 1, axis=(0, -1, 0), mass=m,
               inertia=(0.5 * m * r ** 2, m * (2 * L) ** 2 / 12, m * (2 * L) ** 2 / 12),
               limits=(-4, 4), capsule=((-L, 0, 0), (L, 0, 0), r))
    b.add_spring("none", 1, (0, 0, 1), 2, (0, 0, 0.5), 0.0, 0.0)
    return b.build(end_effector=("pitch", (0, 0, 0)), check_springs=False)


def free_run(model, q0, qd0=None, duration=2.0, boxes=(BOX,), **kw):
    q0 = np.atleast_2d(q0)
    batch = Batch.build(model, q0, q_initial=q0, qd_initial=qd0, stiffness=0.0, damping=0.0,
                        rest_mode="kinematic")
    return simulate(batch, Scene(boxes=list(boxes)), duration=duration, record_every=10,
                    precision="float64", **kw)


@pytest.mark.parametrize("integrator", ["euler", "rk4"])
@pytest.mark.parametrize("tilt", [0.0, 0.3])
def test_dropped_capsule_rests_on_the_box_top_and_the_box_carries_mg(tilt, integrator):
    model = planar_capsule()
    r = CAPSULE["radius"]
    traj = free_run(model, [0.05, TOP + r + 0.05, tilt], duration=3.0, integrator=integrator)
    x, z, pitch = traj.q[0, -1]
    law = BoxContactLaw().laws(model)
    # Hertz: k delta^1.5 = m g (k of the capsule's body, 1 kg)
    expected = (CAPSULE["mass"] * G / law["stiffness"][0]) ** (2 / 3)
    penetration = TOP + r - z
    assert z < TOP + r  # it landed
    assert abs(pitch) < 2e-3, pitch  # and lies flat
    assert penetration < 1e-3  # the stated tolerance: 1 mm
    np.testing.assert_allclose(penetration, expected, rtol=0.05, atol=2e-5)
    assert np.abs(traj.qd[0, -1]).max() < 1e-3  # at rest
    np.testing.assert_allclose(traj.box_force[0, -1, 0], CAPSULE["mass"] * G, rtol=1e-3)


@pytest.mark.parametrize("mu", [0.4, 0.8])
def test_capsule_sticks_below_atan_mu_and_slides_above(mu):
    """Gravity tilted by theta about y (the box top a slope of theta): at rest for
    tan theta < mu (no creep), sliding with a = g (sin theta - mu cos theta) above."""
    r = CAPSULE["radius"]
    box = SolidBox(BOX.center, (3.0, 0.3, 0.1), friction=mu)
    results = {}
    for factor in (0.8, 1.25):
        theta = np.arctan(factor * mu)
        model = planar_capsule(gravity=(G * np.sin(theta), 0.0, -G * np.cos(theta)))
        law = BoxContactLaw().laws(model)
        rest = (CAPSULE["mass"] * G * np.cos(theta) / law["stiffness"][0]) ** (2 / 3)
        traj = free_run(model, [0.0, TOP + r - rest, 0.0], duration=1.0, boxes=(box,))
        results[factor] = (traj, theta)
    traj, _ = results[0.8]
    x = traj.q[0, :, 0]
    assert abs(x[-1] - x[len(x) // 2]) < 1e-6  # sticks: no creep in the second half
    assert abs(x[-1]) < 1e-3  # only the stiction spring's elastic give
    traj, theta = results[1.25]
    t, x = traj.t, traj.q[0, :, 0]
    fit = np.polyfit(t[t > 0.2], x[t > 0.2], 2)
    expected = G * (np.sin(theta) - mu * np.cos(theta))
    np.testing.assert_allclose(2 * fit[0], expected, rtol=0.05)


# ---- reaches into a box -----------------------------------------------------------------------
def test_arm_reach_into_a_box_stops_at_its_surface():
    """A target 5 cm inside a desk in front of the arm: without contact the hand ends there;
    with the desk solid it ends outside, on the surface, and the desk carries a force. At
    dt = 0.5 ms: at 1 ms the arm pressed on the desk oscillates at the step rate (docs)."""
    from warp_ep.reach import run_reach

    target = np.array([[0.45, -0.25]])
    desk = SolidBox(center=(0.55, 0.0, -0.25), half_extents=(0.15, 0.5, 0.1))  # x from 0.4
    free = run_reach("arm3", target, duration=1.5)
    assert desk.signed_distance(free.trajectory.hand[0, -1]) < -0.04  # inside without contact
    solid = run_reach("arm3", target, duration=1.5, dt=5e-4, boxes=[desk])
    hand = solid.trajectory.hand[0]
    sd = desk.signed_distance(hand)
    assert sd.min() > 0.0  # never inside
    assert sd[-1] < 0.03  # stopped at the surface (the hand capsule's radius is 2.5 cm)
    force = solid.trajectory.box_force[0, :, 0]
    assert force[-1] > 1.0 and np.isfinite(force).all()
    assert np.ptp(force[-20:]) < 1e-3 * force[-1]  # pressing steadily
    assert solid.trajectory.status[0] != 2


def capsule_depths(model, q, box):
    """Deepest penetration (m, > 0 inside) of each capsule of ``model`` at posture q in box,
    by sampling its axis."""
    from warp_ep.models.kinematics import body_transforms, point_world

    shapes = BoxContactLaw.shapes(model)
    rot, pos = body_transforms(model, q)
    t = np.linspace(0, 1, 201)[:, None]
    depth = []
    for k, b in enumerate(shapes["body"]):
        a = point_world(rot, pos, b, shapes["from"][k])
        c = point_world(rot, pos, b, shapes["to"][k])
        depth.append(shapes["radius"][k] - box.signed_distance(a + t * (c - a)).min())
    return dict(zip(shapes["names"], depth))


def test_humanoid_hand_lowered_into_a_table_stops_on_its_top():
    """The humanoid's hand goes over the table (the planner's via point), to 12 cm above the
    target, then down to a target 2 cm inside the top. Without contact the index fingertip
    (the hand point) ends there; with the table solid the fingers (capsules of 3-18 g) land on
    the top and carry the arm's push, and the hand point stays above it."""
    from warp_ep import plan

    model = get_model("humanoid")
    table = SolidBox(center=(0.42, -0.2, 0.85), half_extents=(0.15, 0.25, 0.02))
    obstacle = plan.Box(center=table.center, size=tuple(2 * h for h in table.half_extents))
    over = plan.plan_reach(model, np.array([[0.42, -0.2, 0.97]]), obstacle=obstacle,
                           clearance=0.12)
    down = plan.minimum_energy_posture(model, np.array([[0.42, -0.2, 0.85]]))
    assert over.n_eps[0] == 2 and over.reachable[0] and down.reachable[0]
    batch = Batch.build(model, np.concatenate([over.ep_q, down.q[:, None]], axis=1),
                        stiffness=2 * model.spring_stiffness, ramp_steps=1600, switch_tol=0.02)
    run = dict(duration=4.0, dt=5e-4, record_every=20)
    free = simulate(batch, **run)
    assert free.ep_start_step[0, 2] > 0  # the last EP was set
    assert table.signed_distance(free.hand[0, -1]) < -0.019  # 2 cm inside
    solid = simulate(batch, Scene(boxes=[table]), **run)
    assert solid.ep_start_step[0, 2] > 0 and solid.status[0] == 1  # settled
    assert table.signed_distance(solid.hand[0]).min() > 0.0
    depth = capsule_depths(model, solid.q[0, -1], table)
    touching = [name for name, d in depth.items() if d > 0]
    fingers = ("thumb", "index", "middle", "ring", "little")
    assert touching and all(any(f in name for f in fingers) for name in touching), touching
    assert max(depth.values()) < 0.01  # the 3-9 g phalanges are soft: < 1 cm under the push
    force = solid.box_force[0, :, 0]
    assert force[-1] > 5.0 and np.ptp(force[-10:]) < 0.01 * force[-1]


def test_an_instance_without_boxes_is_unchanged_by_a_neighbour_with_one():
    from warp_ep import plan

    model = get_model("arm3")
    targets = np.array([[0.45, -0.25], [0.40, -0.10]])
    eps = plan.minimum_energy_posture(model, plan.targets_to_world(model, targets))
    desk = SolidBox(center=(0.55, 0.0, -0.25), half_extents=(0.15, 0.5, 0.1))
    batch = Batch.build(model, eps.q, stiffness=1e4, damping=470, ramp_steps=600)
    both = simulate(batch, Scene(boxes=[[desk], None]), duration=1.0)
    # alone, with a box out of reach: the same kernel (the one built with boxes), no contact
    far = SolidBox(center=(5.0, 0.0, 0.0), half_extents=(0.1, 0.1, 0.1))
    alone = simulate(batch.select([1]), Scene(boxes=[far]), duration=1.0)
    assert np.nanmax(both.box_force[0]) > 1.0  # instance 0 did hit its box
    assert np.isnan(both.box_force[1]).all()
    for key in ("q", "qd", "hand", "energy"):
        np.testing.assert_array_equal(getattr(both, key)[1], getattr(alone, key)[0])
    # and two worker processes give the same as one
    second_only = Scene(boxes=[None, [desk]])
    split = simulate(batch, second_only, duration=1.0, workers=2)
    one = simulate(batch, second_only, duration=1.0)
    np.testing.assert_array_equal(split.q, one.q)
    np.testing.assert_array_equal(split.box_force, one.box_force)


# ---- input errors -------------------------------------------------------------------------------
def test_bad_boxes_are_input_errors_naming_field_and_value():
    with pytest.raises(InputError, match=r"box.half_extents\[1\]=-0.1"):
        SolidBox((0, 0, 0), (0.1, -0.1, 0.1))
    with pytest.raises(InputError, match="box.friction=-0.5"):
        SolidBox((0, 0, 0), (0.1, 0.1, 0.1), friction=-0.5)
    with pytest.raises(InputError, match="box.center"):
        SolidBox((0, 0), (0.1, 0.1, 0.1))
    with pytest.raises(InputError, match="box_contact.frequency_hz"):
        BoxContactLaw(frequency_hz=0.0)
    model = get_model("arm3")
    batch = Batch.build(model, model.q_initial[None], stiffness=1e4, damping=470)
    with pytest.raises(InputError, match="one entry per instance"):
        simulate(batch, Scene(boxes=[None, None]), duration=0.01)
    # a box through the upper arm at the start posture
    with pytest.raises(InputError, match="overlaps body 'shoulder'"):
        simulate(batch, Scene(boxes=[SolidBox((0.0, 0.0, -0.15), (0.1, 0.1, 0.05))]),
                 duration=0.01)
    # per instance: the second instance's second box is the one that overlaps
    pair = Batch.build(model, np.repeat(model.q_initial[None], 2, axis=0), stiffness=1e4,
                       damping=470)
    clear = SolidBox((1.0, 0.0, 0.0), (0.1, 0.1, 0.1))
    through_hand = SolidBox((0.3, 0.0, -0.69), (0.02, 0.02, 0.02))
    with pytest.raises(InputError, match=r"boxes\[1\]\[1\].*'wrist'.*instance 1"):
        simulate(pair, Scene(boxes=[[clear], [clear, through_hand]]), duration=0.01)


def test_reach_command_with_a_solid_obstacle(tmp_path):
    """`warp-ep reach --obstacle ... --obstacle-contact`: the humanoid's via-point reach over
    the table of test_cli, with the table solid; box_force is recorded and the hand never
    enters the table."""
    import json
    import subprocess
    import sys

    out = tmp_path / "solid"
    cmd = [sys.executable, "-m", "warp_ep.cli", "reach", "--model", "humanoid", "--targets",
           "0.42,-0.2,0.95", "--obstacle", "0.42,-0.2,0.85,0.3,0.5,0.04", "--obstacle-contact",
           "--dt", "0.0005", "--T", "1600", "--duration", "1.5", "--no-progress",
           "--out", str(out)]
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr
    assert "solid obstacle" in proc.stdout
    meta = json.loads((out / "run.json").read_text())
    assert meta["options"]["obstacle_contact"] is True
    assert meta["options"]["solid_boxes"][0][0]["friction"] == 0.8
    traj = np.load(out / "trajectory.npz")
    assert traj["box_force"].shape == (1, traj["q"].shape[1], 1)
    assert np.isfinite(traj["box_force"]).all()
    table = SolidBox((0.42, -0.2, 0.85), (0.15, 0.25, 0.02))
    assert table.signed_distance(traj["hand"][0]).min() > 0.0
    bad = subprocess.run(cmd[:-1] + [str(tmp_path / "bad"), "--obstacle-friction", "-1"],
                         capture_output=True, text=True, timeout=600)
    assert bad.returncode == 2 and "obstacle_friction=-1.0" in bad.stderr


def test_via_reach_sweep_task_with_a_solid_desk(tmp_path):
    """Sweep task via-reach, desk_contact 0 / 1: the target 2 cm over the desk top, less than the
    hand capsule's radius (2.5 cm): with the desk solid the hand rests on it (desk_force > 0)
    and stops higher than without."""
    from warp_ep.sweep import open_sweep, parse_spec, run_sweep

    spec = parse_spec({"task": "via-reach",
                       "fixed": {"duration": 2.0, "dt": 5e-4, "target": [0.58, -0.21]},
                       "axes": {"desk_contact": {"values": [0, 1]}}, "run": {"shard_size": 2}})
    ds = open_sweep(run_sweep(spec, tmp_path / "via.zarr", workers=1, progress=False))
    contact = ds.desk_contact.values
    force = ds.desk_force.values
    assert np.isnan(force[contact == 0]).all()
    assert (force[contact == 1] > 1.0).all()
    error = ds.final_error.values
    assert error[contact == 0][0] < 0.01  # reaches the target through the desk's top layer
    assert error[contact == 1][0] > 0.003  # held on the desk
    top = -0.25 + 0.02  # the default desk: centre z -0.25, 4 cm thick
    assert ds.hand_path.values[contact == 1][0, -1, 1] > top  # the hand ends above its top


@pytest.mark.parametrize("dt", [5e-4, 1e-3])
def test_fingers_flexed_fast_into_a_box_stop_on_it(dt):
    """The hand alone (model `hand`, 3-18 g phalanges): every finger's EP flexed 1.2 rad,
    reached in 10 ms, with a box under the fingers. Without it the fingers sweep through the
    box and curl past it; with it they strike it (joint speeds of a few hundred rad/s) and stop
    on it, stable at 1 ms as at 0.5 ms, < 1 cm deep at the strike, < 3 mm at rest, pressing
    steadily."""
    model = get_model("hand")
    ep = np.clip(model.q_initial + 1.2, model.joint_lower, model.joint_upper)
    ep[:3] = 0.0  # wrist and thumb stay
    box = SolidBox((0.17, -0.008, -0.06), (0.06, 0.042, 0.03))  # top at z = -0.03
    batch = Batch.build(model, ep[None], ramp_steps=max(1, int(round(0.01 / dt))))
    run = dict(duration=1.0, dt=dt, record_every=10)
    free = simulate(batch, **run)
    swept = max(capsule_depths(model, q, box)["middle_dip"] for q in free.q[0])
    assert swept > 0.02  # the fingertips pass through where the box is
    solid = simulate(batch, Scene(boxes=[box]), **run)
    assert solid.status[0] == 1  # settled
    deepest = max(max(capsule_depths(model, q, box).values()) for q in solid.q[0, 1:])
    assert deepest < 0.01, deepest  # at the strike
    final = capsule_depths(model, solid.q[0, -1], box)
    assert max(final.values()) < 3e-3  # at rest
    for finger in ("index", "middle", "ring", "little"):
        assert max(final[f"{finger}_{j}"] for j in ("mcp", "pip", "dip")) > 0  # each rests on it
    force = solid.box_force[0, :, 0]
    assert force[-1] > 1.0 and np.ptp(force[-20:]) < 1e-3


def test_a_box_out_of_reach_changes_nothing():
    """The kernels built with boxes give, away from every box, the plain kernels' motion (the
    same physics source; at most float32 round-off apart) and a zero box force."""
    model = get_model("arm3")
    batch = Batch.build(model, np.tile(model.q_initial, (2, 1)) + 0.2, ramp_steps=100)
    far = SolidBox(center=(5.0, 0.0, 0.0), half_extents=(0.1, 0.1, 0.1))
    with_box = simulate(batch, Scene(boxes=[far]), duration=0.3)
    plain = simulate(batch, duration=0.3)
    assert np.abs(plain.q[:, -1] - plain.q[:, 0]).max() > 0.05  # moving
    np.testing.assert_allclose(with_box.q, plain.q, atol=1e-6, rtol=0)
    assert (with_box.box_force == 0).all() and np.isnan(plain.box_force).all()
