"""The free cylinder (kernels/free_body.py): free fall, torque-free spin, resting on a table,
and bad input."""

import numpy as np
import pytest

from warp_ep.batch import Batch, simulate
from warp_ep.errors import InputError
from warp_ep.models import PRISMATIC, ModelBuilder
from warp_ep.objects import Cylinder, default_table
from warp_ep.scene import Scene

G = 9.81


def idle_model():
    """A 1-DOF model with nothing to touch: the articulated body the cylinder runs beside."""
    b = ModelBuilder("idle")
    b.add_body("z", -1, joint_type=PRISMATIC, axis=(0, 0, 1), mass=1.0, inertia=(0.01,) * 3,
               limits=(-10, 10))
    b.add_spring("none", -1, (0.0, 0.0, 10.0), 0, (0.0, 0.0, 0.0), 0.0, 0.0)
    return b.build(end_effector=("z", (0, 0, 0)), check_springs=False)


def run(cylinder, n=1, table=None, **kw):
    model = idle_model()
    batch = Batch.build(model, np.zeros((n, 1)), stiffness=0.0, damping=0.0,
                        rest_mode="kinematic")
    kw.setdefault("precision", "float64")
    return simulate(batch, Scene(cylinder=cylinder, table=table), **kw)


def rotation(quat):
    x, y, z, w = quat
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                     [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                     [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])


def test_free_fall_matches_g_t2_over_2():
    dt = 1e-3
    traj = run(Cylinder(position=(0.1, -0.2, 2.0), velocity=(0.3, 0.0, 0.0)), duration=1.0,
               dt=dt, record_every=10)
    t = traj.t
    z = traj.object_pose[0, :, 2]
    # semi-implicit Euler: z_n = z0 - g dt^2 n (n + 1) / 2 = z0 - g t^2 / 2 - g t dt / 2
    np.testing.assert_allclose(z, 2.0 - 0.5 * G * t * (t + dt), atol=1e-9)
    assert np.all(np.abs(z - (2.0 - 0.5 * G * t ** 2)) <= 0.5 * G * t * dt + 1e-9)
    np.testing.assert_allclose(traj.object_pose[0, :, 0], 0.1 + 0.3 * t, atol=1e-9)
    np.testing.assert_allclose(traj.object_velocity[0, :, 2], -G * t, atol=1e-9)
    # the quaternion stays the identity (no torque, no spin)
    np.testing.assert_allclose(traj.object_pose[0, :, 3:], [[0, 0, 0, 1]] * len(t), atol=1e-12)


def test_torque_free_spin_conserves_momentum_and_energy():
    """A tumbling cylinder (spin about a tilted axis, wobbling): angular momentum is kept to
    rounding by construction; kinetic energy to 1e-5 over 2 s (midpoint rotation)."""
    cyl = Cylinder(mass=0.4, radius=0.03, height=0.12, position=(0, 0, 5.0),
                   angular_velocity=(3.0, -1.0, 25.0))
    traj = run(cyl, duration=2.0, dt=1e-3, record_every=20)
    inertia = np.diag(cyl.inertia()[0])
    momentum, energy = [], []
    for pose, vel in zip(traj.object_pose[0], traj.object_velocity[0]):
        R = rotation(pose[3:])
        I_w = R @ inertia @ R.T
        w = vel[3:]
        momentum.append(I_w @ w)
        energy.append(0.5 * w @ I_w @ w)
    momentum, energy = np.array(momentum), np.array(energy)
    np.testing.assert_allclose(np.linalg.norm(traj.object_pose[0, :, 3:], axis=1), 1.0,
                               atol=1e-12)
    np.testing.assert_allclose(momentum, momentum[:1].repeat(len(momentum), 0), rtol=0,
                               atol=1e-10 * np.linalg.norm(momentum[0]))
    assert np.ptp(energy) / energy[0] < 1e-5, np.ptp(energy) / energy[0]
    # it really wobbles: the body axis moves through a cone about the momentum
    axes = np.array([rotation(p[3:])[:, 2] for p in traj.object_pose[0]])
    assert np.ptp(axes[:, 0]) > 0.05


@pytest.mark.parametrize("precision", ["float32", "float64"])
def test_cylinder_on_table_comes_to_rest_without_drift(precision):
    cyl = Cylinder(mass=0.4, radius=0.03, height=0.12, position=(0.2, 0.1, 0.07))
    traj = run(cyl, duration=3.0, dt=1e-3, record_every=50, table=default_table(0.0),
               precision=precision)
    pose, vel = traj.object_pose[0], traj.object_velocity[0]
    late = traj.t >= 1.0
    assert np.abs(vel[late]).max() < 1e-3  # at rest
    drift = np.abs(pose[late, :3] - pose[-1, :3]).max()
    assert drift < 2e-6, drift  # no creep on the table (stiction)
    np.testing.assert_allclose(pose[-1, :2], (0.2, 0.1), atol=1e-6)
    penetration = 0.06 - pose[-1, 2]
    assert 0 < penetration < 2e-4, penetration
    np.testing.assert_allclose(traj.table_force[0, -1], 0.4 * G, rtol=1e-3)
    np.testing.assert_allclose(np.abs(pose[-1, 3:]), (0, 0, 0, 1), atol=1e-4)  # upright


@pytest.mark.parametrize("field, value", [("mass", -0.3), ("radius", 0.0), ("height", np.nan)])
def test_bad_cylinder_names_the_field(field, value):
    with pytest.raises(InputError, match=f"cylinder.{field}"):
        Cylinder(**{field: value})


def test_per_instance_cylinders_and_no_cylinder_stays_nan():
    traj = run(Cylinder(mass=[0.3, 0.5], position=[(0, 0, 1.0), (0, 0, 2.0)]), n=2,
               duration=0.1)
    np.testing.assert_allclose(traj.object_pose[:, 0, 2], [1.0, 2.0])
    assert np.isfinite(traj.object_pose).all()
    plain = run(None, duration=0.05)
    assert np.isnan(plain.object_pose).all()
