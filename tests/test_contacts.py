"""Ground contact: resting penetration, stick/slide on a slope at atan(mu), long-run stability,
and the friction cone."""

import numpy as np
import pytest

from warp_ep.batch import Batch, simulate
from warp_ep.models import PRISMATIC, ModelBuilder
from warp_ep.scene import Ground, Scene

G = 9.81


def dropped_sphere(radius=0.05, mass=1.0):
    """A ball on a vertical slide (q = height of its centre)."""
    b = ModelBuilder("ball")
    b.add_body("z", -1, joint_type=PRISMATIC, axis=(0, 0, 1), mass=mass,
               inertia=(0.4 * mass * radius**2,) * 3, limits=(-1, 5), q_initial=0.3)
    b.add_spring("none", -1, (0.0, 0.0, 10.0), 0, (0.0, 0.0, 0.0), 0.0, 0.0)
    b.add_contact_sphere("ball", 0, (0, 0, 0), radius)
    return b.build(end_effector=("z", (0, 0, 0)), check_springs=False)


def planar_box(half=(0.1, 0.05), mass=2.0):
    """A box free in the x-z plane (slide x, slide z, pitch) with spheres at its 4 corners."""
    b = ModelBuilder("box")
    b.add_body("x", -1, joint_type=PRISMATIC, axis=(1, 0, 0), limits=(-10, 10))
    b.add_body("z", 0, joint_type=PRISMATIC, axis=(0, 0, 1), limits=(-10, 10))
    a, c = half
    b.add_body("pitch", 1, axis=(0, -1, 0), mass=mass,
               inertia=(mass * (c**2 + 0.05**2) / 3, mass * (a**2 + c**2) / 3,
                        mass * (a**2 + 0.05**2) / 3), limits=(-4, 4))
    for k, (sx, sz) in enumerate(((-1, -1), (1, -1), (-1, 1), (1, 1))):
        b.add_contact_sphere(f"corner{k}", 2, (sx * a, 0, sz * c), 0.005)
    b.add_spring("none", 1, (0, 0, 1), 2, (0, 0, 0.5), 0.0, 0.0)
    return b.build(end_effector=("pitch", (0, 0, 0)), check_springs=False)


def free_batch(model, q0):
    q0 = np.atleast_2d(q0)
    return Batch.build(model, q0, q_initial=q0, stiffness=0.0, damping=0.0,
                       rest_mode="kinematic")


def test_dropped_sphere_comes_to_rest_with_small_penetration():
    model = dropped_sphere()
    ground = Ground(stiffness=2e6, damping=3.0)
    traj = simulate(free_batch(model, [0.3]), Scene(ground=ground), duration=3.0,
                    record_every=10, precision="float64")
    height = traj.q[0, :, 0]
    penetration = 0.05 - height[-1]
    expected = (1.0 * G / 2e6) ** (2 / 3)  # Hertz: k delta^1.5 = m g
    assert height.min() < 0.05  # it did land
    assert abs(penetration - expected) < 1e-5, (penetration, expected)
    assert penetration < 1e-3  # the stated tolerance: 1 mm
    assert abs(traj.qd[0, -1, 0]) < 1e-4  # at rest
    np.testing.assert_allclose(traj.contact_force[0, -1, 0], G, rtol=1e-3)  # carries its weight


@pytest.mark.parametrize("mu", [0.4, 0.8])
def test_box_sticks_below_atan_mu_and_slides_above(mu):
    model = planar_box()
    critical = np.degrees(np.arctan(mu))
    travel = {}
    for angle in (critical - 1.0, critical + 1.0):
        ground = Ground.slope(angle, friction=mu)
        a = np.radians(angle)
        # rest the box on the slope: its bottom face on the plane, rotated with it
        lift = 0.05 + 0.005 - 1e-4
        q0 = [-lift * np.sin(a), lift * np.cos(a), a]
        traj = simulate(free_batch(model, q0), Scene(ground=ground), duration=2.0,
                        record_every=20, precision="float64")
        along = traj.q[0, :, 0] * np.cos(a) + traj.q[0, :, 1] * np.sin(a)
        settled = np.searchsorted(traj.t, 0.5)  # after the landing transient
        travel[angle] = along[settled] - along[-1]  # distance slid down the slope
    below, above = travel[critical - 1.0], travel[critical + 1.0]
    assert abs(below) < 1e-4, below  # sticks: no creep at all once settled
    # slides: Coulomb a = g (sin - mu cos), from 0.5 s to 2 s
    acc = G * (np.sin(np.radians(critical + 1)) - mu * np.cos(np.radians(critical + 1)))
    expected = 0.5 * acc * (2.0**2 - 0.5**2)
    assert above > 0.5 * expected and above > 0.02, (above, expected)


def test_long_resting_contact_stays_finite():
    model = planar_box()
    traj = simulate(free_batch(model, [0.0, 0.0549, 0.0]), Scene(ground=Ground()),
                    duration=100.0, record_every=1000)
    assert traj.status[0] != 2
    assert np.all(np.isfinite(traj.q)) and np.all(np.isfinite(traj.contact_force))
    assert abs(traj.q[0, -1, 0]) < 1e-3  # did not wander
    # the four corners carry the weight together
    np.testing.assert_allclose(np.nansum(traj.contact_force[0, -1]), 2.0 * G, rtol=1e-2)


def test_friction_never_leaves_the_cone():
    """A box thrown along the ground decelerates at exactly mu g while sliding."""
    model = planar_box()
    mu = 0.5
    q0 = np.array([[0.0, 0.0549, 0.0]])
    batch = Batch.build(model, q0, q_initial=q0, qd_initial=[[2.0, 0.0, 0.0]], stiffness=0.0,
                        damping=0.0, rest_mode="kinematic")
    traj = simulate(batch, Scene(ground=Ground(friction=mu)), duration=0.3, record_every=10,
                    precision="float64")
    v = traj.qd[0, :, 0]
    t = traj.t
    sliding = (t > 0.05) & (v > 0.3)
    decel = -np.polyfit(t[sliding], v[sliding], 1)[0]
    assert abs(decel - mu * G) < 0.05 * mu * G, decel


def test_light_fingertip_sphere_rests_on_the_ground_at_1ms():
    """A 4 g fingertip-sized ball (the humanoid's distal phalanges weigh 3-4 g): with the
    ground's constants scaled to its mass (Ground.reference_mass, the default) it lands and
    rests at dt = 1 ms; with the foot-sized constants unscaled it is launched."""
    model = dropped_sphere(radius=0.008, mass=0.004)
    scaled = simulate(free_batch(model, [0.05]), Scene(ground=Ground()), duration=1.0,
                      dt=1e-3, precision="float64")
    assert scaled.status[0] == 1  # settled
    penetration = 0.008 - scaled.q[0, -1, 0]
    assert 0 < penetration < 1e-3, penetration
    np.testing.assert_allclose(scaled.contact_force[0, -1, 0], 0.004 * G, rtol=1e-3)
    unscaled = simulate(free_batch(model, [0.05]), Scene(ground=Ground(reference_mass=0.0)),
                        duration=1.0, dt=1e-3, precision="float64")
    assert np.nanmax(unscaled.q[0, :, 0]) > 1.0  # thrown far above its drop height


def test_sphere_scale_leaves_feet_alone():
    from warp_ep.models import get_model

    model = get_model("humanoid")
    scale = dict(zip(model.contact_names, Ground().sphere_scale(model)))
    assert scale["r_heel"] == scale["l_toe"] == 1.0
    assert 0.005 < scale["r_index_tip"] < 0.01
    with pytest.raises(Exception, match="reference_mass"):
        Ground(reference_mass=-1.0)
