"""Contacts with the free cylinder (kernels/object_contacts.py): the geometry against a
brute-force oracle, the friction cone, and a cylinder squeezed between two pads that holds
when mu * N > m g and slips when mu * N < m g (+-10 %)."""

import numpy as np
import pytest
import warp as wp

from warp_ep import simulator as sim
from warp_ep.batch import Batch, simulate
from warp_ep.models import PRISMATIC, ModelBuilder
from warp_ep.objects import Cylinder, HandContact
from warp_ep.scene import Scene

G = 9.81


# ---- the contact law and the geometry, one call at a time -------------------------------
K64 = sim.kernels("float64")
vec3d = K64.types.vec3
oc = K64.object_contacts


@wp.kernel(enable_backward=False, module="test_object_contacts")
def law_kernel(delta: wp.array(dtype=wp.float64), normal: wp.array(dtype=vec3d),
               v_rel: wp.array(dtype=vec3d), stretch: wp.array(dtype=vec3d),
               mu: wp.array(dtype=wp.float64), force: wp.array(dtype=vec3d),
               f_n: wp.array(dtype=wp.float64), new_stretch: wp.array(dtype=vec3d)):
    i = wp.tid()
    f, n, s = oc.contact_law(delta[i], normal[i], v_rel[i], stretch[i], wp.float64(3e5),
                             wp.float64(2.0), mu[i], wp.float64(5e3), wp.float64(3.0))
    force[i] = f
    f_n[i] = n
    new_stretch[i] = s


@wp.kernel(enable_backward=False, module="test_object_contacts")
def geometry_kernel(x: wp.array(dtype=vec3d), dist: wp.array(dtype=wp.float64),
                    normal: wp.array(dtype=vec3d), surface: wp.array(dtype=vec3d)):
    i = wp.tid()
    d, n, s = oc.point_cylinder(x[i], wp.float64(0.03), wp.float64(0.06))
    dist[i] = d
    normal[i] = n
    surface[i] = s


def launch(kernel, inputs, outputs):
    arrays = [wp.array(np.ascontiguousarray(a), dtype=t) for a, t in inputs]
    outs = [wp.zeros(shape, dtype=t) for shape, t in outputs]
    wp.launch(kernel, dim=len(inputs[0][0]), inputs=arrays + outs)
    return [o.numpy() for o in outs]


def test_friction_force_stays_inside_the_cone():
    rng = np.random.default_rng(3)
    n = 2000
    normal = rng.normal(size=(n, 3))
    normal /= np.linalg.norm(normal, axis=1, keepdims=True)
    delta = rng.uniform(1e-5, 3e-3, n)
    v_rel = rng.normal(scale=0.3, size=(n, 3))
    stretch = rng.normal(scale=3e-3, size=(n, 3))
    mu = rng.uniform(0.1, 1.5, n)
    force, f_n, new = launch(law_kernel, [(delta, wp.float64), (normal, vec3d), (v_rel, vec3d),
                                          (stretch, vec3d), (mu, wp.float64)],
                             [(n, vec3d), (n, wp.float64), (n, vec3d)])
    along = np.einsum("ij,ij->i", force, normal)
    tangential = force - along[:, None] * normal
    np.testing.assert_allclose(along, f_n, rtol=1e-12, atol=1e-12)
    assert (f_n >= 0).all()
    size = np.linalg.norm(tangential, axis=1)
    assert (size <= mu * f_n * (1 + 1e-12) + 1e-12).all()
    on_cone = size > mu * f_n * (1 - 1e-9)
    assert 0.1 * n < on_cone.sum() < 0.9 * n  # both sticking and slipping cases were drawn
    # a slipping contact's spring is left exactly on the cone, tangential to the normal
    spring = np.linalg.norm(new, axis=1) * 5e3
    assert (spring[on_cone] <= (mu * f_n)[on_cone] * (1 + 1e-9) + 1e-12).all()
    np.testing.assert_allclose(np.einsum("ij,ij->i", new, normal), 0, atol=1e-15)


def brute_force_surface(x, radius=0.03, half=0.06, n=400):
    """Nearest surface point of the solid cylinder by dense sampling of its surface."""
    theta = np.linspace(0, 2 * np.pi, n, endpoint=False)
    z = np.linspace(-half, half, n // 2)
    side = np.stack(np.broadcast_arrays(radius * np.cos(theta)[:, None],
                                        radius * np.sin(theta)[:, None], z[None, :]), -1)
    rr = np.linspace(0, radius, n // 4)
    caps = [np.stack(np.broadcast_arrays(rr[None, :] * np.cos(theta)[:, None],
                                         rr[None, :] * np.sin(theta)[:, None],
                                         np.full((1, 1), s * half)), -1) for s in (-1, 1)]
    pts = np.concatenate([side.reshape(-1, 3)] + [c.reshape(-1, 3) for c in caps])
    d = np.linalg.norm(pts - x, axis=1)
    return d.min()


def test_point_cylinder_distance_matches_brute_force():
    rng = np.random.default_rng(5)
    x = rng.uniform(-0.08, 0.08, size=(300, 3))
    dist, normal, surface = launch(geometry_kernel, [(x, vec3d)],
                                   [(300, wp.float64), (300, vec3d), (300, vec3d)])
    inside = (np.hypot(x[:, 0], x[:, 1]) <= 0.03) & (np.abs(x[:, 2]) <= 0.06)
    assert inside.any() and (~inside).any()
    oracle = np.array([brute_force_surface(p) for p in x])
    np.testing.assert_allclose(np.abs(dist), oracle, atol=5e-4)  # the sampling resolution
    assert np.all((dist < 0) == inside)
    np.testing.assert_allclose(np.linalg.norm(normal, axis=1), 1.0, atol=1e-12)
    # the surface point lies along the normal at the signed distance
    np.testing.assert_allclose(surface + dist[:, None] * normal, x, atol=1e-12)


# ---- a cylinder squeezed between two pads -------------------------------------------------
PAD_RADIUS, PAD_MASS = 0.01, 0.05
CYL = dict(mass=0.4, radius=0.03, height=0.12)


def pads_model():
    """Two spherical pads on horizontal slides (joint 0 from -x pushing +x, joint 1 mirrored);
    q = how far each pad has moved towards the cylinder axis from |x| = 0.05 m."""
    b = ModelBuilder("pads")
    for k, side in enumerate((-1.0, 1.0)):
        b.add_body(f"pad{k}", -1, joint_type=PRISMATIC, axis=(-side, 0, 0),
                   pos=(side * 0.05, 0, 0), mass=PAD_MASS, inertia=(1e-5,) * 3,
                   limits=(-0.1, 0.1), capsule=((0, 0, 0), (0, 0, 0), PAD_RADIUS))
        b.add_spring(f"pad{k}", -1, (side * 1.0, 0, 0), k, (0, 0, 0), 0.0, 0.0)
    return b.build(end_effector=("pad0", (0, 0, 0)), check_springs=False)


def squeeze(ratio, friction=0.8, stiffness=2e3, duration=1.0, height=CYL["height"],
            integrator="euler"):
    """Pads pressing with a total normal force N such that mu N = ratio * m g, each pad
    starting at its static penetration (so the force is there from t = 0)."""
    model = pads_model()
    contact = HandContact(friction=friction)
    law = contact.laws(model)
    total = ratio * CYL["mass"] * G / friction
    per_pad = 0.5 * total
    depth = (per_pad / law["stiffness"][0]) ** (2 / 3)
    q0 = 0.05 - CYL["radius"] - PAD_RADIUS + depth
    q_ep = q0 + per_pad / stiffness  # the joint spring's EP is past the contact
    batch = Batch.build(model, [[q_ep, q_ep]], q_initial=[[q0, q0]], stiffness=stiffness,
                        damping=20.0, ramp_steps=1, spring_mode="joint", rest_mode="kinematic")
    cylinder = Cylinder(**{**CYL, "height": height}, position=(0, 0, 0))
    traj = simulate(batch, Scene(cylinder=cylinder, hand_contact=contact), duration=duration,
                    dt=1e-3, record_every=10, precision="float64", integrator=integrator)
    return traj, total


@pytest.mark.parametrize("integrator", ["euler", "rk4"])
@pytest.mark.parametrize("friction", [0.5, 1.0])
def test_squeezed_cylinder_holds_when_mu_n_exceeds_mg(friction, integrator):
    traj, total = squeeze(1.1, friction=friction, integrator=integrator)
    z = traj.object_pose[0, :, 2]
    grip = traj.object_force[0].sum(axis=1)
    np.testing.assert_allclose(grip[1:], total, rtol=0.02)  # the squeeze is as planned
    assert z.min() > -2e-3, z.min()  # only the stiction springs' elastic sag
    assert abs(z[-1] - z[len(z) // 2]) < 1e-5  # and no creep in the second half


@pytest.mark.parametrize("integrator", ["euler", "rk4"])
@pytest.mark.parametrize("friction", [0.5, 1.0])
def test_squeezed_cylinder_slips_when_mu_n_is_below_mg(friction, integrator):
    # a tall cylinder, so that the pads stay on its side while it slides 0.1 m
    traj, total = squeeze(0.9, friction=friction, duration=0.5, height=0.6,
                          integrator=integrator)
    z = traj.object_pose[0, :, 2]
    t = traj.t
    assert z[-1] < -0.05, z[-1]
    np.testing.assert_allclose(traj.object_force[0, 1:].sum(axis=1), total, rtol=0.02)
    # it slides down with Coulomb friction: a = g - mu N / m
    fit = np.polyfit(t[t > 0.1], z[t > 0.1], 2)
    expected = G - friction * total / CYL["mass"]
    np.testing.assert_allclose(-2 * fit[0], expected, rtol=0.1)


def test_hand_and_cylinder_forces_are_equal_and_opposite():
    """A pad sliding freely along x (no spring, no gravity) strikes a floating cylinder a
    little off-centre: the x-momentum of pad + cylinder is the same before, during and after
    the contact (the pad's slide only takes y and z forces), and the cylinder is set spinning
    by the friction."""
    b = ModelBuilder("striker", gravity=(0.0, 0.0, 0.0))
    b.add_body("pad", -1, joint_type=PRISMATIC, axis=(1, 0, 0), pos=(-0.06, 0.012, 0.0),
               mass=PAD_MASS, inertia=(1e-5,) * 3, limits=(-1, 1),
               capsule=((0, 0, 0), (0, 0, 0), PAD_RADIUS))
    b.add_spring("none", -1, (-2.0, 0.012, 0.0), 0, (0, 0, 0), 0.0, 0.0)
    model = b.build(end_effector=("pad", (0, 0, 0)), check_springs=False)
    batch = Batch.build(model, [[0.0]], q_initial=[[0.0]], qd_initial=[[0.5]], stiffness=0.0,
                        damping=0.0, rest_mode="kinematic", spring_mode="joint")
    scene = Scene(cylinder=Cylinder(**CYL, position=(0, 0, 0)),
                  hand_contact=HandContact(friction=0.8))
    traj = simulate(batch, scene, duration=0.3, dt=1e-3, record_every=1, precision="float64")
    momentum = PAD_MASS * traj.qd[0, :, 0] + CYL["mass"] * traj.object_velocity[0, :, 0]
    np.testing.assert_allclose(momentum, PAD_MASS * 0.5, rtol=1e-10)
    touched = traj.object_force[0, :, 0] > 0
    assert touched.any() and not touched[-1]  # it struck and came off
    assert traj.object_velocity[0, -1, 0] > 0.05  # the cylinder was pushed away ...
    assert abs(traj.object_velocity[0, -1, 5]) > 0.01  # ... and spun about its axis
