"""Physical invariants: energy conservation without springs and gravity, pendulum period; on the
engine's default integrator (semi-implicit Euler) in both precisions, and on RK4."""

from dataclasses import replace

import numpy as np
import pytest

from warp_ep.batch import Batch, simulate
from warp_ep.models import ModelBuilder, get_model


def test_rk4_conserves_energy_without_springs_or_gravity():
    batch = free_arm_batch()
    traj = simulate(batch, duration=10.0, dt=1e-3, integrator="rk4", precision="float64",
                    record_every=100)
    energy = traj.energy
    drift = np.abs(energy - energy[:, :1]).max(axis=1) / np.abs(energy[:, 0])
    assert np.all(energy[:, 0] > 0.1)  # really moving
    assert drift.max() < 1e-6, drift


def free_arm_batch():
    """arm3 without springs or gravity, thrown from four random states (kinetic energy only)."""
    model = replace(get_model("arm3"), gravity=np.zeros(3))
    rng = np.random.default_rng(0)
    N = 4
    q0 = model.q_initial + rng.uniform(-0.3, 0.3, size=(N, 3))
    qd0 = rng.normal(scale=3.0, size=(N, 3))
    return Batch.build(model, q0, q_initial=q0, qd_initial=qd0, stiffness=0.0, damping=0.0,
                       rest_mode="kinematic")


@pytest.mark.parametrize("precision", ["float64", "float32"])
def test_euler_energy_error_is_first_order_in_dt(precision):
    """Semi-implicit Euler is not symplectic for a multibody's q-dependent kinetic energy: the
    energy error of 10 s of free flight is first order in dt (measured: ~4 % at 1 ms, half of
    that at 0.5 ms, in both precisions). A wrong inertia, Coriolis term or integrator step
    breaks either the size or the order."""
    batch = free_arm_batch()
    drift = {}
    for dt in (1e-3, 5e-4):
        traj = simulate(batch, duration=10.0, dt=dt, precision=precision,
                        record_every=int(round(0.1 / dt)))
        energy = traj.energy.astype(float)
        assert np.all(energy[:, 0] > 0.1)  # really moving
        drift[dt] = np.abs(energy - energy[:, :1]).max(axis=1) / energy[:, 0]
    assert drift[1e-3].max() < 0.05, drift
    order = np.log2(drift[1e-3] / drift[5e-4])
    assert np.all(np.abs(order - 1.0) < 0.1), order


def pendulum(length=0.8, mass=1.3, radius=0.05):
    b = ModelBuilder("pendulum")
    b.add_body("hinge", -1, axis=(0, -1, 0), mass=mass, com=(length, 0, 0),
               inertia=(0.0, 0.4 * mass * radius**2, 0.4 * mass * radius**2),
               limits=(-np.pi, np.pi), q_initial=-np.pi / 2)
    b.add_spring("unused", -1, (0.0, 0.0, 0.1), 0, (length, 0.0, 0.0), 0.0, 0.0)
    return b.build(end_effector=("hinge", (length, 0, 0)), check_springs=False)


@pytest.mark.parametrize("integrator, precision",
                         [("euler", "float64"), ("euler", "float32"), ("rk4", "float64")])
def test_small_angle_pendulum_period(integrator, precision):
    length, mass, radius, g = 0.8, 1.3, 0.05, 9.81
    model = pendulum(length, mass, radius)
    amplitude = 0.01
    q0 = np.array([[-np.pi / 2 + amplitude]])
    batch = Batch.build(model, q0, q_initial=q0, stiffness=0.0, damping=0.0,
                        rest_mode="kinematic")
    traj = simulate(batch, duration=8.0, dt=1e-3, integrator=integrator, precision=precision,
                    record_every=1)
    theta = traj.q[0, :, 0].astype(float) + np.pi / 2
    t = traj.t
    up = np.flatnonzero((theta[:-1] < 0) & (theta[1:] >= 0))
    crossings = t[up] - theta[up] * (t[up + 1] - t[up]) / (theta[up + 1] - theta[up])
    measured = np.mean(np.diff(crossings))
    pivot_inertia = mass * length**2 + 0.4 * mass * radius**2
    expected = 2 * np.pi * np.sqrt(pivot_inertia / (mass * g * length))
    expected *= 1 + amplitude**2 / 16  # first finite-amplitude correction
    assert len(crossings) >= 4
    assert abs(measured / expected - 1) < 1e-3, (measured, expected)
