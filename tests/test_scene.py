"""The Scene of a run (warp_ep/scene.py): bad input names the field, a walker in a Scene runs
the kernels with exactly the scene's pieces, a Scene pickles (the worker processes get one),
and the package's top-level names."""

import pickle
import subprocess
import sys

import numpy as np
import pytest

from warp_ep.batch import FALLEN, Batch, simulate
from warp_ep.boxes import BoxContactLaw, SolidBox
from warp_ep.errors import InputError
from warp_ep.models import get_model
from warp_ep.objects import Cylinder, HandContact, default_table
from warp_ep.scene import FallTest, Ground, Scene
from warp_ep.simd import simulate_simd
from warp_ep.walk import walk_batch

WALKER = get_model("humanoid-walk")
ARM = get_model("arm3")
DESK = SolidBox(center=(0.55, 0.0, -0.25), half_extents=(0.15, 0.5, 0.1))


# ---- validation -------------------------------------------------------------------------------
@pytest.mark.parametrize("scene, n, field", [
    (Scene(fall=FallTest("head")), 1, "fall.body"),  # arm3 has shoulder, elbow and wrist
    (Scene(table=default_table(0.8)), 1, "table"),  # a table holds up the cylinder only
    (Scene(boxes=[None, [DESK], None]), 2, "boxes"),  # per instance: 3 entries for 2
    (Scene(boxes=[DESK, "desk"]), 1, "boxes[1]"),
    (Scene(boxes=[[DESK], ["desk"]]), 2, "boxes[1][0]"),
    (Scene(boxes=5), 1, "boxes"),
    (Scene(cylinder=Cylinder(mass=[0.3, 0.4, 0.5])), 2, "cylinder.mass"),
    (Scene(ground="floor"), 1, "ground"),
    (Scene(fall="wrist"), 1, "fall"),
    (Scene(cylinder=default_table()), 1, "cylinder"),
    (Scene(cylinder=Cylinder(), table=HandContact()), 1, "table"),
    (Scene(hand_contact=BoxContactLaw()), 1, "hand_contact"),
    (Scene(box_contact=HandContact()), 1, "box_contact"),
])
def test_validate_names_the_bad_field(scene, n, field):
    with pytest.raises(InputError) as err:
        scene.validate(ARM, n)
    assert err.value.field == field


@pytest.mark.parametrize("make, field", [
    (lambda: FallTest(3), "fall.body"),
    (lambda: FallTest("pelvis", float("nan")), "fall.height"),
    (lambda: FallTest("pelvis", "low"), "fall.height"),
])
def test_a_bad_fall_test_names_its_field(make, field):
    with pytest.raises(InputError) as err:
        make()
    assert err.value.field == field


def test_simulate_validates_the_scene():
    batch = Batch.build(ARM, ARM.q_initial[None])
    with pytest.raises(InputError) as err:
        simulate(batch, Scene(fall=FallTest("pelvis")), duration=0.01)
    assert err.value.field == "fall.body" and "'wrist'" in str(err.value)
    with pytest.raises(InputError) as err:  # a Ground where the Scene goes
        simulate(batch, Ground(), duration=0.01)
    assert err.value.field == "scene"


def test_good_scenes_pass():
    Scene().validate(ARM, 3)
    Scene(ground=Ground(), fall=FallTest("wrist", -1.0), boxes=DESK,
          box_contact=BoxContactLaw()).validate(ARM, 3)
    Scene(boxes=[[DESK], None, DESK]).validate(ARM, 3)  # per instance
    Scene(cylinder=Cylinder(mass=[0.3, 0.4, 0.5]), table=default_table(0.8),
          hand_contact=HandContact()).validate(ARM, 3)


# ---- the walker in a Scene ---------------------------------------------------------------------
def walkers():
    """9 walkers (pushes of 0 to 3 cm) on the ground; with the fall height 1 cm below the
    standing hip, 5 of them drop their pelvis below it within 0.1 s."""
    return walk_batch(WALKER, {"push": np.linspace(0.0, 0.03, 9)}, dt=1e-3)


def test_a_walker_scene_reaches_the_lane_kernel_as_its_pieces():
    """simulate(batch, Scene(ground, fall)) gives bit for bit what the lane kernel's own entry
    point gives for the same ground, fall body and fall height, on the rest lengths that
    simulate computed (it returns them)."""
    batch = walkers()
    height = WALKER.meta["hip_height_m"] - 0.01
    ground = Ground(friction=0.8)
    run = dict(duration=0.1, dt=1e-3, record_every=5)
    traj = simulate(batch, Scene(ground=ground, fall=FallTest("pelvis", height)), **run)
    pieces = simulate_simd(batch, traj.ep_rest_length, traj.initial_rest_length, steps=100,
                           dt=1e-3, record_every=5, max_speed=1e3, ground=ground,
                           fall_body="pelvis", fall_height=height)
    assert 0 < (traj.status == FALLEN).sum() < len(batch)  # the fall test did act
    assert np.nanmax(traj.contact_force) > 0  # and the ground
    assert np.array_equal(traj.status == FALLEN, pieces["status"] == FALLEN)
    for key in ("q", "qd", "hand", "energy", "contact_force", "ep_start_step"):
        assert np.array_equal(getattr(traj, key), pieces[key], equal_nan=True), key


def test_a_walker_scene_runs_the_same_pickled_and_in_worker_processes():
    """The Scene after a pickle round trip, and split over two worker processes (which get it
    pickled, cut with Scene.select), gives the same trajectories."""
    batch = walkers()
    scene = Scene(ground=Ground(), fall=FallTest("pelvis", WALKER.meta["hip_height_m"] - 0.01))
    run = dict(duration=0.1, record_every=5)
    one = simulate(batch, scene, **run)
    again = simulate(batch, pickle.loads(pickle.dumps(scene)), **run)
    split = simulate(batch, scene, workers=2, **run)
    assert 0 < (one.status == FALLEN).sum() < len(batch)
    for other in (again, split):
        assert np.array_equal(other.status, one.status)
        for key in ("q", "qd", "contact_force"):
            assert np.array_equal(getattr(other, key), getattr(one, key), equal_nan=True), key


# ---- pickling, selection, immutability --------------------------------------------------------
def test_a_scene_pickles_with_every_field():
    scene = Scene(ground=Ground.slope(5.0), fall=FallTest("pelvis", 0.55),
                  cylinder=Cylinder(mass=(0.3, 0.5), position=((0, 0, 1.0), (0, 0, 2.0))),
                  table=default_table(0.8), hand_contact=HandContact(friction=0.7),
                  boxes=[[DESK], None], box_contact=BoxContactLaw(spread=0.4))
    assert pickle.loads(pickle.dumps(scene)) == scene


def test_select_cuts_per_instance_cylinders_and_boxes():
    scene = Scene(ground=Ground(), cylinder=Cylinder(mass=[0.3, 0.4, 0.5]),
                  boxes=[[DESK], None, [DESK, DESK]])
    part = scene.select(slice(1, 3), 3)
    assert part.ground is scene.ground
    assert np.array_equal(part.cylinder.mass, [0.4, 0.5])
    assert part.boxes == ((), (DESK, DESK))
    shared = Scene(boxes=[DESK]).select([0, 2], 3)  # boxes every instance has stay theirs
    assert shared.boxes == ((DESK,), (DESK,))


def test_a_scene_keeps_its_boxes_when_the_callers_list_changes():
    boxes = [[DESK], None]
    scene = Scene(boxes=boxes)
    boxes[0].append(DESK)
    boxes.append(None)
    assert scene.boxes == ((DESK,), None)


# ---- the package's top level ------------------------------------------------------------------
def test_the_top_level_names():
    import warp_ep
    import warp_ep.batch
    import warp_ep.scene
    from warp_ep import Batch, FallTest, Ground, Scene, get_model, simulate  # noqa: F401

    assert warp_ep.Batch is warp_ep.batch.Batch and warp_ep.simulate is warp_ep.batch.simulate
    assert warp_ep.Scene is warp_ep.scene.Scene
    assert warp_ep.Ground is warp_ep.batch.Ground  # (warp_ep.batch.Ground stays importable)
    assert all(hasattr(warp_ep, name) for name in warp_ep.__all__)
    batch = warp_ep.Batch.build(warp_ep.get_model("arm3"), ARM.q_initial[None])
    assert warp_ep.simulate(batch, warp_ep.Scene(), duration=0.01).q.shape[0] == 1


def test_import_warp_ep_loads_neither_warp_nor_the_simulator():
    code = ("import sys, warp_ep; print(sorted(m for m in sys.modules if m == 'warp' or "
            "m.startswith(('warp.', 'warp_ep.kernels', 'warp_ep.batch', 'warp_ep.scene'))))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True)
    assert out.stdout.strip() == "[]"
