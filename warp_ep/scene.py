"""The environment of a run: what the bodies touch, and when an instance counts as fallen.

A :class:`Scene` goes to :func:`warp_ep.batch.simulate` next to the
:class:`~warp_ep.batch.Batch` (the bodies, their springs and EP schedules). Every field is
optional; ``Scene()`` is free space under gravity with no fall test::

    from warp_ep.scene import FallTest, Ground, Scene

    walkers = Scene(ground=Ground(), fall=FallTest("pelvis", height=0.55))
    traj = simulate(batch, walkers, duration=5.0, dt=5e-4)

Each piece is defined next to its physics and re-exported here, so that one import gives
everything a scene is built from: :class:`Ground` (warp_ep/ground.py, kernels/simd_contacts.py),
:class:`Cylinder` and :class:`HandContact` (warp_ep/objects.py, kernels/free_body.py and
kernels/object_contacts.py), :class:`SolidBox` and :class:`BoxContactLaw` (warp_ep/boxes.py,
kernels/box_contacts.py).
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from .boxes import BoxContactLaw, SolidBox, instance_boxes
from .errors import InputError
from .ground import Ground
from .models import Model
from .objects import Cylinder, HandContact

__all__ = ["Scene", "FallTest", "Ground", "Cylinder", "HandContact", "SolidBox",
           "BoxContactLaw"]


@dataclass(frozen=True)
class FallTest:
    """An instance is flagged FALLEN, and its integration stops, once the origin of body
    ``body`` (a name from ``model.body_names``, e.g. "pelvis") is below ``height`` (m, world
    z). The walking task uses the pelvis at 60 % of the standing hip height."""

    body: str
    height: float = 0.0  # m, world z

    def __post_init__(self):
        if not isinstance(self.body, str):
            raise InputError("fall.body", self.body, "must be a body name (a str)")
        if not (isinstance(self.height, (int, float, np.number)) and np.isfinite(self.height)):
            raise InputError("fall.height", self.height, "must be a finite number of metres")


@dataclass(frozen=True)
class Scene:
    """The environment of a run (module docstring). Every field may be None: absent.

    ``ground``: :class:`Ground`, the plane ``normal . x = offset`` (m) that the model's
    contact spheres (heels, toes, fingertip balls) touch, with its contact law (N/m^1.5, s/m,
    friction coefficient, N/m, N s/m). None: no ground.

    ``fall``: :class:`FallTest`, the body and height (m) below which an instance counts as
    fallen. None: no fall test.

    ``cylinder``: :class:`Cylinder`, one free solid cylinder per instance (mass kg, radius and
    height m, position m, orientation a unit quaternion x, y, z, w, velocity m/s, angular
    velocity rad/s; each a scalar or one value per instance) that the model's capsules touch.
    None: no cylinder.

    ``table``: :class:`Ground`, the plane the cylinder stands on
    (:func:`warp_ep.objects.default_table`). Only the cylinder touches it, so it needs
    ``cylinder`` (for a table the body touches, add a solid box). None: the cylinder falls
    freely.

    ``hand_contact``: :class:`HandContact`, the contact law of the capsules against the
    cylinder (friction coefficient, target frequencies Hz, reference penetration m, damping
    ratios, nominal object mass kg). None: ``HandContact()``.

    ``boxes``: static axis-aligned :class:`SolidBox` obstacles (centre and half extents m,
    friction coefficient) that every capsule of the model touches: one box or a sequence of
    boxes (every instance has them), or a sequence with one entry per instance, each None, a
    box or a sequence of boxes (:func:`warp_ep.boxes.instance_boxes`). None: no boxes.

    ``box_contact``: :class:`BoxContactLaw`, the contact law of the capsules against boxes
    (target frequencies Hz, reference penetration m, damping ratios, largest penetration at
    the start posture m). None: ``BoxContactLaw()``.

    A contact law without its object (``hand_contact`` without ``cylinder``, ``box_contact``
    without ``boxes``) is unused. Lists given as ``boxes`` are copied into tuples, so a scene
    does not change when the caller's list does.
    """

    ground: Ground | None = None
    fall: FallTest | None = None
    cylinder: Cylinder | None = None
    table: Ground | None = None
    hand_contact: HandContact | None = None
    boxes: object = None
    box_contact: BoxContactLaw | None = None

    def __post_init__(self):
        object.__setattr__(self, "boxes", _as_tuples(self.boxes))

    def validate(self, model: Model, n_instances: int) -> None:
        """Raise :class:`InputError` naming the first bad field for a batch of ``n_instances``
        of ``model`` (the start-posture overlap of boxes is checked by ``simulate``, which
        knows the start postures)."""
        for name, kind in (("ground", Ground), ("fall", FallTest), ("cylinder", Cylinder),
                           ("table", Ground), ("hand_contact", HandContact),
                           ("box_contact", BoxContactLaw)):
            value = getattr(self, name)
            if value is not None and not isinstance(value, kind):
                raise InputError(name, type(value).__name__,
                                 f"must be a warp_ep.scene.{kind.__name__} or None")
        if self.fall is not None and self.fall.body not in model.body_names:
            raise InputError("fall.body", self.fall.body,
                             f"model {model.name!r} has no body of that name; its bodies "
                             f"are {list(model.body_names)}")
        if self.table is not None and self.cylinder is None:
            raise InputError("table", self.table,
                             "needs a cylinder: only the free cylinder touches the table (for "
                             "a table the body touches, add a SolidBox to boxes)")
        if self.cylinder is not None:
            self.cylinder.per_instance(n_instances)  # one value, or one per instance
        if not (self.boxes is None or isinstance(self.boxes, (SolidBox, tuple))):
            raise InputError("boxes", type(self.boxes).__name__,
                             "must be a SolidBox, a sequence of them, or one entry per instance")
        instance_boxes(self.boxes, n_instances)  # the entries' forms and their count

    def select(self, index, n_instances: int) -> "Scene":
        """The scene of instances ``index`` (a slice or indices) of a batch of
        ``n_instances``: per-instance cylinders and boxes go with their instances."""
        cylinder = None if self.cylinder is None else self.cylinder.select(index, n_instances)
        boxes = self.boxes
        if boxes is not None:
            per_instance = instance_boxes(boxes, n_instances)
            boxes = [per_instance[i] for i in np.arange(n_instances)[index]]
        return replace(self, cylinder=cylinder, boxes=boxes)


def _as_tuples(boxes):
    """``boxes`` with the sequence and its sequence entries made tuples; None, a box or
    anything that is not a sequence is kept as it is (:meth:`Scene.validate` checks the
    forms)."""
    if boxes is None or isinstance(boxes, SolidBox) or not isinstance(boxes, (list, tuple)):
        return boxes
    return tuple(tuple(entry) if isinstance(entry, (list, tuple)) else entry
                 for entry in boxes)
