"""Export a :class:`~warp_ep.models.model.Model` as MuJoCo MJCF XML (the physics oracle and peer).

The exported file describes the same multibody system that warp_ep simulates, so MuJoCo can act
as an independent reference (:mod:`warp_ep.mujoco_ref`) and as a CPU baseline for benchmarks.

Mapping
-------
* **Bodies** are nested per ``model.parent`` (MuJoCo orders them depth-first, which may differ
  from warp_ep's order: look bodies/joints up by name). ``pos`` = ``joint_pos``, ``quat`` from
  ``joint_rot``. Body and joint names are ``model.body_names``.
* **Joints**: one per body, at the body origin: ``hinge`` for REVOLUTE, ``slide`` for PRISMATIC,
  ``axis`` = ``joint_axis`` (body frame, exactly warp_ep's convention: the joint acts after the
  fixed ``joint_pos``/``joint_rot`` transform), ``armature`` = ``joint_armature`` (MuJoCo adds
  it to the mass matrix's diagonal, as warp_ep's ABA adds it to the joint's D_i). No joint
  damping, friction loss or stiffness (all 0), because warp_ep has none.
* **Joint limits**: warp_ep applies no joint-limit forces, so by default every joint is written
  with ``limited="false"`` and its ``range`` (radians or metres). MuJoCo stores the range in
  ``jnt_range`` (so it can be read back) but never enforces it. ``limited=True`` writes
  ``limited="true"`` instead, which adds MuJoCo's limit constraints (not warp_ep physics).
* **Inertia** is explicit: ``<inertial pos=com mass fullinertia>`` per body, with
  ``compiler inertiafromgeom="false"`` so that geoms add nothing. MuJoCo diagonalises the
  inertia (``body_inertia`` + ``body_iquat``).
* **Massless bodies** (warp_ep's massless frames of multi-DOF joints): MuJoCo refuses a moving
  body with zero mass or zero inertia ("mass and inertia of moving bodies must be larger than
  mjMINVAL") even when its descendants carry mass, and ``fullinertia`` must have positive
  eigenvalues. Such bodies therefore get a placeholder mass :data:`MASSLESS_MASS` and inertia
  :data:`MASSLESS_INERTIA` (times the identity) at their ``com``; a body with mass but a
  (near-)singular inertia (a point mass) gets :data:`MASSLESS_INERTIA` added to its inertia's
  diagonal. Both are recorded in an XML comment on the body. A moving body whose whole subtree
  has no mass has a singular mass matrix in warp_ep too, so :func:`to_mjcf` rejects it.
* **Geometry**: one capsule per body with ``capsule_radius > 0`` (``fromto`` from
  ``capsule_from``/``capsule_to``; a sphere if they coincide), ``contype=0 conaffinity=0`` unless
  ``contacts=True`` (warp_ep has no contacts; with ``contacts=False`` the contact flag is
  disabled as well).
* **Springs**: sites ``<spring>_a`` / ``<spring>_b`` at each spring's attachment points (world
  points in ``worldbody``) and one ``<spatial>`` tendon per spring named ``model.spring_names[s]``
  with ``stiffness`` = K, ``damping`` = B and ``springlength="l_r l_r"`` (both ends of MuJoCo's
  dead band equal), i.e. tension ``K (l - l_r) + B dl/dt`` exactly as paper Eq. 6. The default
  rest length is each spring's length at ``q_initial``.
* A site ``end_effector`` marks the end-effector point; a keyframe ``initial`` holds ``q_initial``
  (in MuJoCo's qpos order).
* ``<option>``: ``timestep`` = dt, ``gravity`` = ``model.gravity``, ``integrator``.
"""

from __future__ import annotations

import os
import tempfile
from xml.sax.saxutils import quoteattr

import numpy as np

from ..errors import InputError, ModelError
from . import kinematics
from .model import PRISMATIC, Model

MASSLESS_MASS = 1e-9  # kg, placeholder for warp_ep's massless frames (MuJoCo needs mass > 0)
MASSLESS_INERTIA = 1e-12  # kg m^2, placeholder inertia (eigenvalue floor)
INTEGRATORS = ("Euler", "RK4", "implicit", "implicitfast")
END_EFFECTOR_SITE = "end_effector"
INITIAL_KEY = "initial"


def _f(x) -> str:
    """A float written so that it reads back bit-exactly."""
    return repr(float(x))


def _v(values) -> str:
    return " ".join(_f(x) for x in np.asarray(values, dtype=float).ravel())


def mat_to_quat(rot: np.ndarray) -> np.ndarray:
    """Unit quaternion (w, x, y, z) of a proper rotation matrix (Shepperd's method)."""
    r = np.asarray(rot, dtype=float)
    tr = np.trace(r)
    if tr > 0:
        s = 2.0 * np.sqrt(1.0 + tr)
        q = [0.25 * s, (r[2, 1] - r[1, 2]) / s, (r[0, 2] - r[2, 0]) / s, (r[1, 0] - r[0, 1]) / s]
    elif r[0, 0] > r[1, 1] and r[0, 0] > r[2, 2]:
        s = 2.0 * np.sqrt(1.0 + r[0, 0] - r[1, 1] - r[2, 2])
        q = [(r[2, 1] - r[1, 2]) / s, 0.25 * s, (r[0, 1] + r[1, 0]) / s, (r[0, 2] + r[2, 0]) / s]
    elif r[1, 1] > r[2, 2]:
        s = 2.0 * np.sqrt(1.0 + r[1, 1] - r[0, 0] - r[2, 2])
        q = [(r[0, 2] - r[2, 0]) / s, (r[0, 1] + r[1, 0]) / s, 0.25 * s, (r[1, 2] + r[2, 1]) / s]
    else:
        s = 2.0 * np.sqrt(1.0 + r[2, 2] - r[0, 0] - r[1, 1])
        q = [(r[1, 0] - r[0, 1]) / s, (r[0, 2] + r[2, 0]) / s, (r[1, 2] + r[2, 1]) / s, 0.25 * s]
    q = np.array(q)
    q /= np.linalg.norm(q)
    return q if q[0] >= 0 else -q


def _per_spring(model: Model, value, default, field: str, allow_zero: bool = True) -> np.ndarray:
    if value is None:
        return np.asarray(default, dtype=float)
    arr = np.asarray(value, dtype=float)
    if arr.ndim == 0:
        arr = np.full(model.n_springs, float(arr))
    if arr.shape != (model.n_springs,):
        raise InputError(field, value, f"must be a scalar or {model.n_springs} numbers "
                                       f"(one per spring of model {model.name!r})")
    if not np.all(np.isfinite(arr)) or np.any(arr < 0):
        raise InputError(field, value, "must be finite and >= 0")
    return arr


def export_inertial(model: Model, i: int) -> tuple[float, np.ndarray, str]:
    """(mass, 3x3 inertia about the com, note) written for body i; see the module docstring."""
    mass = float(model.body_mass[i])
    inertia = np.array(model.body_inertia[i], dtype=float)
    if mass <= 0.0:
        return MASSLESS_MASS, MASSLESS_INERTIA * np.eye(3), (
            f"massless in warp_ep: placeholder mass {MASSLESS_MASS:g} kg, "
            f"inertia {MASSLESS_INERTIA:g} kg m^2 (MuJoCo needs mass > 0 on moving bodies)")
    if np.linalg.eigvalsh(inertia).min() < MASSLESS_INERTIA:
        return mass, inertia + MASSLESS_INERTIA * np.eye(3), (
            f"singular inertia in warp_ep: {MASSLESS_INERTIA:g} kg m^2 added to the diagonal")
    return mass, inertia, ""


def to_mjcf(model: Model, *, dt: float = 1e-3, integrator: str = "RK4", stiffness=None,
            damping=None, rest_length=None, contacts: bool = False, ground: bool = False,
            limited: bool = False) -> str:
    """The MJCF XML text of ``model``; see the module docstring for the mapping.

    ``stiffness``, ``damping``, ``rest_length``: per-spring overrides (scalar or ``n_springs``
    numbers) of K, B and the rest length (default: ``model.spring_stiffness``,
    ``model.spring_damping`` and each spring's length at ``model.q_initial``).
    """
    if not (np.isfinite(dt) and dt > 0):
        raise InputError("dt", dt, "must be a finite number > 0 (seconds)")
    if integrator not in INTEGRATORS:
        raise InputError("integrator", integrator, f"must be one of {list(INTEGRATORS)}")
    K = _per_spring(model, stiffness, model.spring_stiffness, "stiffness")
    B = _per_spring(model, damping, model.spring_damping, "damping")
    default_rest = (kinematics.spring_lengths(model, model.q_initial)
                    if model.n_springs else np.zeros(0))
    L = _per_spring(model, rest_length, default_rest, "rest_length")

    n = model.n_dof
    children: list[list[int]] = [[] for _ in range(n)]
    roots: list[int] = []
    for i in range(n):
        (roots if model.parent[i] < 0 else children[int(model.parent[i])]).append(i)

    # A moving body whose subtree has no mass has a singular mass matrix (in warp_ep too).
    subtree = np.array(model.body_mass, dtype=float)
    for i in reversed(range(n)):
        if model.parent[i] >= 0:
            subtree[model.parent[i]] += subtree[i]
    for i in range(n):
        if subtree[i] <= 0.0:
            raise ModelError(f"model {model.name!r}: body {model.body_names[i]!r} and all its "
                             "descendants are massless, so its joint has no inertia; it cannot "
                             "be simulated (by warp_ep or MuJoCo)")

    site_names = [f"{s}_{end}" for s in model.spring_names for end in ("a", "b")]
    site_names.append(END_EFFECTOR_SITE)
    if len(set(site_names)) != len(site_names):
        raise ModelError(f"model {model.name!r}: spring names {list(model.spring_names)} give "
                         f"duplicate MuJoCo site names {site_names}")
    sites_on: dict[int, list[tuple[str, np.ndarray]]] = {}
    for s, name in enumerate(model.spring_names):
        sites_on.setdefault(int(model.spring_body_a[s]), []).append(
            (f"{name}_a", model.spring_point_a[s]))
        sites_on.setdefault(int(model.spring_body_b[s]), []).append(
            (f"{name}_b", model.spring_point_b[s]))
    sites_on.setdefault(int(model.end_effector_body), []).append(
        (END_EFFECTOR_SITE, model.end_effector_point))

    lines = [
        f"<mujoco model={quoteattr(model.name)}>",
        "  <!-- exported by warp_ep.models.mjcf; joint ranges are stored but not enforced "
        "(limited=\"false\") unless exported with limited=True -->" if not limited else
        "  <!-- exported by warp_ep.models.mjcf with limited=True: MuJoCo enforces joint limits, "
        "warp_ep does not -->",
        '  <compiler angle="radian" inertiafromgeom="false" autolimits="false"/>',
        f'  <option timestep="{_f(dt)}" gravity="{_v(model.gravity)}" '
        f'integrator="{integrator}">',
        '    <flag contact="disable"/>' if not (contacts or ground)
        else '    <flag contact="enable"/>',
        "  </option>",
        "  <default>",
        '    <joint damping="0" armature="0" frictionloss="0" stiffness="0"/>',
        '    <site size="0.005" rgba="0.9 0.2 0.2 1"/>',
        "  </default>",
        "  <worldbody>",
    ]
    for name, point in sites_on.get(-1, []):
        lines.append(f'    <site name={quoteattr(name)} pos="{_v(point)}"/>')
    if ground:
        # ground=True: the floor z = ground_z against the model's contact spheres only (as in
        # warp_ep); spheres collide with the floor (contype 1 & conaffinity 1), not each other
        z = float(model.meta.get("ground_z", 0.0))
        lines.append(f'    <geom name="floor" type="plane" size="0 0 1" pos="0 0 {_f(z)}" '
                     'contype="0" conaffinity="1" rgba="0.6 0.6 0.6 1"/>')
    spheres: dict[int, list] = {}
    if ground:
        for k in range(model.n_contacts):
            spheres.setdefault(int(model.contact_body[k]), []).append(k)

    order: list[int] = []  # MuJoCo's body order (depth-first)
    contact = '1' if contacts else '0'

    def emit(i: int, depth: int) -> None:
        order.append(i)
        pad = "  " * depth
        name = quoteattr(model.body_names[i])
        lines.append(f"{pad}<body name={name} pos=\"{_v(model.joint_pos[i])}\" "
                     f"quat=\"{_v(mat_to_quat(model.joint_rot[i]))}\">")
        jtype = "slide" if model.joint_type[i] == PRISMATIC else "hinge"
        lines.append(f"{pad}  <joint name={name} type=\"{jtype}\" pos=\"0 0 0\" "
                     f"axis=\"{_v(model.joint_axis[i])}\" "
                     f"armature=\"{_f(model.joint_armature[i])}\" "
                     f"limited=\"{'true' if limited else 'false'}\" "
                     f"range=\"{_f(model.joint_lower[i])} {_f(model.joint_upper[i])}\"/>")
        mass, inertia, note = export_inertial(model, i)
        if note:
            lines.append(f"{pad}  <!-- {note} -->")
        full = [inertia[0, 0], inertia[1, 1], inertia[2, 2],
                inertia[0, 1], inertia[0, 2], inertia[1, 2]]
        lines.append(f"{pad}  <inertial pos=\"{_v(model.body_com[i])}\" mass=\"{_f(mass)}\" "
                     f"fullinertia=\"{_v(full)}\"/>")
        radius = float(model.capsule_radius[i])
        if radius > 0:
            a, b = model.capsule_from[i], model.capsule_to[i]
            common = (f'size="{_f(radius)}" contype="{contact}" conaffinity="{contact}" '
                      f'mass="0" rgba="0.8 0.7 0.6 1"')
            if np.linalg.norm(b - a) > 1e-12:
                lines.append(f"{pad}  <geom name={name} type=\"capsule\" "
                             f"fromto=\"{_v(np.concatenate([a, b]))}\" {common}/>")
            else:
                lines.append(f"{pad}  <geom name={name} type=\"sphere\" pos=\"{_v(a)}\" "
                             f"{common}/>")
        for site, point in sites_on.get(i, []):
            lines.append(f'{pad}  <site name={quoteattr(site)} pos="{_v(point)}"/>')
        for k in spheres.get(i, []):
            lines.append(f'{pad}  <geom name={quoteattr("contact_" + model.contact_names[k])} '
                         f'type="sphere" pos="{_v(model.contact_point[k])}" '
                         f'size="{_f(model.contact_radius[k])}" contype="1" conaffinity="0" '
                         'mass="0" rgba="0.9 0.3 0.3 1"/>')
        for c in children[i]:
            emit(c, depth + 1)
        lines.append(f"{pad}</body>")

    for r in roots:
        emit(r, 2)
    lines.append("  </worldbody>")

    if model.n_springs:
        lines.append("  <tendon>")
        for s, name in enumerate(model.spring_names):
            lines.append(f"    <spatial name={quoteattr(name)} stiffness=\"{_f(K[s])}\" "
                         f"damping=\"{_f(B[s])}\" springlength=\"{_f(L[s])} {_f(L[s])}\" "
                         'width="0.004" rgba="0.2 0.4 0.9 1">')
            lines.append(f"      <site site={quoteattr(name + '_a')}/>")
            lines.append(f"      <site site={quoteattr(name + '_b')}/>")
            lines.append("    </spatial>")
        lines.append("  </tendon>")

    # MuJoCo's qpos order is its depth-first body order (one scalar joint per body).
    qpos = [model.q_initial[i] for i in order]
    lines += ["  <keyframe>", f'    <key name="{INITIAL_KEY}" qpos="{_v(qpos)}"/>',
              "  </keyframe>", "</mujoco>", ""]
    return "\n".join(lines)


def write_mjcf(model: Model, path, **kw) -> str:
    """Write :func:`to_mjcf` text to ``path`` atomically (temp file + ``os.replace``)."""
    text = to_mjcf(model, **kw)
    path = os.fspath(path)
    folder = os.path.dirname(os.path.abspath(path))
    os.makedirs(folder, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=".tmp-", suffix=".xml", dir=folder)
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as fh:
            fh.write(text)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException:
        try:
            os.unlink(tmp)
        except FileNotFoundError:
            pass
        raise
    return path
