"""Tests of warp_ep.export_usd: stage validity, layout, FK agreement, metadata, bad inputs."""

from __future__ import annotations

import dataclasses
import math
import os
import time

import numpy as np
import pytest

pxr = pytest.importorskip("pxr")
from pxr import Gf, Sdf, Usd, UsdGeom  # noqa: E402

from warp_ep import export_usd as ex  # noqa: E402
from warp_ep.errors import InputError  # noqa: E402
from warp_ep.export_usd import export_usd, read_body_world_transform  # noqa: E402
from warp_ep.models import get_model  # noqa: E402
from warp_ep.models.kinematics import body_transforms, end_effector  # noqa: E402

TOL = 1e-5  # m


@pytest.fixture(scope="module")
def arm():
    return get_model("arm3")


def trajectories(model, n_inst: int, n_frames: int, rate: float = 1000.0, t0: float = 0.0,
                 seed: int = 0):
    """Smooth, distinct joint trajectories (N, F, n) at ``rate`` Hz."""
    rng = np.random.default_rng(seed)
    t = t0 + np.arange(n_frames) / rate
    freq = 0.5 + 2.0 * rng.random((n_inst, 1, model.n_dof))
    phase = 2 * np.pi * rng.random((n_inst, 1, model.n_dof))
    amp = 0.3 + 0.7 * rng.random((n_inst, 1, model.n_dof))
    q = model.q_initial + amp * np.sin(2 * np.pi * freq * t[None, :, None] + phase)
    return t, q


def stage_errors(path: str) -> list[str]:
    """Errors of USD's checker: UsdUtils.ComplianceChecker where usd-core still ships it, else
    (usd-core >= 25.x, e.g. 26.11) every validator of the UsdValidation framework."""
    from pxr import UsdUtils

    if hasattr(UsdUtils, "ComplianceChecker"):
        checker = UsdUtils.ComplianceChecker()
        checker.CheckCompliance(path)
        return list(checker.GetErrors()) + list(checker.GetFailedChecks())
    from pxr import UsdValidation

    validators = UsdValidation.ValidationRegistry().GetOrLoadAllValidators()
    context = UsdValidation.ValidationContext(validators)
    stage = Usd.Stage.Open(path) if isinstance(path, str) else path
    return [e.GetErrorAsString() for e in context.Validate(stage)
            if e.GetType() == UsdValidation.ValidationErrorType.Error]


def code_of(frame_time: float, stage) -> Usd.TimeCode:
    return Usd.TimeCode(round(frame_time * stage.GetTimeCodesPerSecond(), 6))


# ---- stage validity and layout --------------------------------------------------------------------

def test_checker_is_live():
    """The checker used below does flag a stage without upAxis / metersPerUnit / defaultPrim."""
    stage = Usd.Stage.CreateInMemory()
    UsdGeom.Xform.Define(stage, "/World")
    from pxr import UsdUtils

    if hasattr(UsdUtils, "ComplianceChecker"):
        pytest.skip("legacy ComplianceChecker only checks files")
    assert len(stage_errors(stage)) >= 1


@pytest.mark.parametrize("ext", [".usda", ".usdc", ".usd"])
def test_stage_valid_prim_counts_and_samples(tmp_path, arm, ext):
    n_inst, n_frames = 3, 60
    t, q = trajectories(arm, n_inst, n_frames)
    moving = np.tile(np.eye(4), (n_frames, 1, 1))
    moving[:, 0, 3] = np.linspace(0.2, 0.5, n_frames)
    obstacles = [
        {"kind": "box", "center": (0.4, 0.0, -0.2), "size": (0.1, 0.2, 0.05)},
        {"kind": "cylinder", "name": "post", "center": (0.0, 0.0, 0.1), "radius": 0.03,
         "height": 0.4, "axis": "Z", "transform": moving, "shared": True},
    ]
    path = str(tmp_path / f"run{ext}")
    info = export_usd(path, arm, t, q, obstacles=obstacles)
    assert os.listdir(tmp_path) == [f"run{ext}"]  # no temporary file left behind
    header = open(path, "rb").read(8)
    assert header.startswith(b"#usda" if ext == ".usda" else b"PXR-USDC")

    stage = Usd.Stage.Open(path)
    assert stage is not None
    assert stage_errors(path) == []

    prims = list(stage.Traverse())
    n_geom = int(np.sum(arm.capsule_radius > 0))
    per_instance = 1 + arm.n_bodies + n_geom + 1 + 2  # instance, bodies, capsules, scope, box
    expected = 1 + 1 + (1 + 2) + n_inst * per_instance  # World, ground, shared scope+cylinder
    assert len(prims) == expected == info["n_prims"]
    assert len([p for p in prims if p.GetTypeName() == "Capsule"]) == n_inst * n_geom
    assert stage.GetDefaultPrim().GetPath() == Sdf.Path("/World")
    assert stage.GetPrimAtPath("/World/ground").GetTypeName() == "Cube"

    for i in range(n_inst):
        for name in arm.body_names:
            prim = stage.GetPrimAtPath(f"/World/instance_{i:04d}/{name}")
            assert prim.GetTypeName() == "Xform"
            ops = UsdGeom.Xformable(prim).GetOrderedXformOps()
            assert [op.GetOpName() for op in ops] == ["xformOp:transform"]
            assert ops[0].GetAttr().GetNumTimeSamples() == n_frames
    post = stage.GetPrimAtPath("/World/obstacles/post")
    assert post.GetAttribute("xformOp:transform").GetNumTimeSamples() == n_frames
    assert info["n_time_samples"] == n_frames * (n_inst * arm.n_bodies + 1)


# ---- agreement with host forward kinematics -------------------------------------------------------

def test_body_transforms_match_fk(tmp_path, arm):
    n_inst, n_frames = 4, 120
    t, q = trajectories(arm, n_inst, n_frames, seed=3)
    ids = [7, 3, 12, 0]
    path = str(tmp_path / "fk.usdc")
    info = export_usd(path, arm, t, q, instance_ids=ids, spacing=(0.1, 1.5, 0.0))
    stage = Usd.Stage.Open(path)
    rot, pos = body_transforms(arm, q)
    for i, iid in enumerate(ids):
        offset = i * np.array([0.1, 1.5, 0.0])
        for f in (0, 1, 37, n_frames - 1):
            code = code_of(t[f], stage)
            for b, name in enumerate(arm.body_names):
                prim = stage.GetPrimAtPath(f"/World/instance_{iid:04d}/{name}")
                m = np.array(UsdGeom.Xformable(prim).ComputeLocalToWorldTransform(code)).T
                np.testing.assert_allclose(m[:3, :3], rot[i, f, b], atol=1e-9)
                np.testing.assert_allclose(m[:3, 3], pos[i, f, b] + offset, atol=TOL)
                m2 = read_body_world_transform(path, iid, name, t[f])
                np.testing.assert_allclose(m2, m, atol=1e-12)
    assert info["instance_paths"] == [f"/World/instance_{i:04d}" for i in ids]


def _capsule_ends(stage, prim_path, code):
    cap = UsdGeom.Capsule(stage.GetPrimAtPath(prim_path))
    assert cap
    axis = "XYZ".index(cap.GetAxisAttr().Get())
    half = np.zeros(3)
    half[axis] = cap.GetHeightAttr().Get() / 2
    m = cap.ComputeLocalToWorldTransform(code)
    a = m.Transform(Gf.Vec3d(*(-half)))
    b = m.Transform(Gf.Vec3d(*half))
    return np.array(a), np.array(b), cap.GetRadiusAttr().Get()


def test_capsule_endpoints_on_segment_ends(tmp_path, arm):
    n_inst, n_frames = 2, 50
    t, q = trajectories(arm, n_inst, n_frames, seed=5)
    path = str(tmp_path / "caps.usda")
    info = export_usd(path, arm, t, q)
    stage = Usd.Stage.Open(path)
    rot, pos = body_transforms(arm, q)
    tip = end_effector(arm, q)
    spacing = np.array(info["spacing"])
    elbow, wrist = arm.dof_index("elbow"), arm.dof_index("wrist")
    for i in range(n_inst):
        for f in (0, 25, 49):
            code = code_of(t[f], stage)
            off = i * spacing
            a, b, r = _capsule_ends(stage, f"/World/instance_{i:04d}/shoulder/capsule", code)
            np.testing.assert_allclose(a, pos[i, f, 0] + off, atol=TOL)  # shoulder
            np.testing.assert_allclose(b, pos[i, f, elbow] + off, atol=TOL)  # upper arm end
            assert r == pytest.approx(arm.capsule_radius[0])
            a, b, _ = _capsule_ends(stage, f"/World/instance_{i:04d}/elbow/capsule", code)
            np.testing.assert_allclose(a, pos[i, f, elbow] + off, atol=TOL)
            np.testing.assert_allclose(b, pos[i, f, wrist] + off, atol=TOL)  # forearm end
            _, b, _ = _capsule_ends(stage, f"/World/instance_{i:04d}/wrist/capsule", code)
            np.testing.assert_allclose(b, tip[i, f] + off, atol=TOL)  # hand tip


def test_oblique_capsule_and_massless_body(tmp_path, arm):
    """A capsule off every body axis gets an orient op; radius 0 means no Capsule prim."""
    cap_from = np.array(arm.capsule_from)
    cap_to = np.array(arm.capsule_to)
    radius = np.array(arm.capsule_radius)
    cap_from[0], cap_to[0] = (0.01, 0.02, -0.01), (0.30, 0.05, 0.04)
    radius[2] = 0.0
    model = dataclasses.replace(arm, capsule_from=cap_from, capsule_to=cap_to,
                                capsule_radius=radius)
    t, q = trajectories(model, 1, 20, seed=9)
    path = str(tmp_path / "oblique.usda")
    export_usd(path, model, t, q)
    stage = Usd.Stage.Open(path)
    rot, pos = body_transforms(model, q)
    for f in (0, 19):
        code = code_of(t[f], stage)
        a, b, _ = _capsule_ends(stage, "/World/instance_0000/shoulder/capsule", code)
        np.testing.assert_allclose(a, pos[0, f, 0] + rot[0, f, 0] @ cap_from[0], atol=TOL)
        np.testing.assert_allclose(b, pos[0, f, 0] + rot[0, f, 0] @ cap_to[0], atol=TOL)
    assert stage.GetPrimAtPath("/World/instance_0000/wrist").IsValid()
    assert not stage.GetPrimAtPath("/World/instance_0000/wrist/capsule").IsValid()
    assert stage_errors(path) == []


# ---- metadata and time ----------------------------------------------------------------------------

def test_metadata_frame_rate_and_time_codes(tmp_path, arm):
    n_frames = 40
    t, q = trajectories(arm, 2, n_frames, rate=250.0, t0=0.5)
    path = str(tmp_path / "meta.usda")
    info = export_usd(path, arm, t, q)
    stage = Usd.Stage.Open(path)
    assert stage.GetTimeCodesPerSecond() == 250.0
    assert stage.GetFramesPerSecond() == 250.0
    assert stage.GetStartTimeCode() == 125.0  # 0.5 s * 250
    assert stage.GetEndTimeCode() == 125.0 + n_frames - 1
    assert UsdGeom.GetStageUpAxis(stage) == UsdGeom.Tokens.z
    assert UsdGeom.GetStageMetersPerUnit(stage) == 1.0
    attr = stage.GetPrimAtPath("/World/instance_0001/elbow").GetAttribute("xformOp:transform")
    assert attr.GetTimeSamples() == [125.0 + k for k in range(n_frames)]
    assert info["time_codes_per_second"] == 250.0
    assert stage.GetRootLayer().customLayerData["warp_ep"]["model"] == "arm3"


def test_fps_subsamples(tmp_path, arm):
    t, q = trajectories(arm, 2, 201, rate=1000.0)
    path = str(tmp_path / "sub.usdc")
    info = export_usd(path, arm, t, q, fps=100)
    assert info["n_frames"] == 21 and info["n_source_frames"] == 201
    stage = Usd.Stage.Open(path)
    assert stage.GetTimeCodesPerSecond() == 100.0
    assert (stage.GetStartTimeCode(), stage.GetEndTimeCode()) == (0.0, 20.0)
    rot, pos = body_transforms(arm, q)
    spacing = np.array(info["spacing"])
    for k in (0, 7, 20):
        m = read_body_world_transform(path, 1, "wrist", t[10 * k])
        np.testing.assert_allclose(m[:3, 3], pos[1, 10 * k, 2] + spacing, atol=TOL)
        np.testing.assert_allclose(m[:3, :3], rot[1, 10 * k, 2], atol=1e-9)


# ---- params and scores ----------------------------------------------------------------------------

def test_params_and_scores_stored(tmp_path, arm):
    n_inst = 3
    t, q = trajectories(arm, n_inst, 10)
    params = {"K": np.array([6000.0, 7000.0, np.nan]),
              "q_target": np.arange(n_inst * 3, dtype=float).reshape(n_inst, 3),
              "seed": np.array([1, 2, 3]),
              "rise time": np.array([0.1, 0.2, 0.3]),
              "label": "shared"}
    scores = [{"rmse": 0.01, "ok": True}, {"rmse": float("nan"), "ok": False},
              {"rmse": 0.03, "ok": True, "peaks": [1.0, 2.0]}]
    path = str(tmp_path / "params.usda")
    export_usd(path, arm, t, q, params=params, scores=scores, instance_ids=[5, 6, 7])
    stage = Usd.Stage.Open(path)
    for i, iid in enumerate([5, 6, 7]):
        prim = stage.GetPrimAtPath(f"/World/instance_{iid:04d}")
        get = lambda name: prim.GetAttribute(name).Get()  # noqa: E731
        k = get("warp_ep:params:K")
        if i == 2:
            assert math.isnan(k)
        else:
            assert k == params["K"][i]
        assert list(get("warp_ep:params:q_target")) == list(params["q_target"][i])
        assert get("warp_ep:params:seed") == i + 1
        assert get("warp_ep:params:label") == "shared"
        rise = prim.GetAttribute("warp_ep:params:rise_time")
        assert rise.Get() == params["rise time"][i] and rise.GetDisplayName() == "rise time"
        assert prim.GetAttribute("warp_ep:params:K").IsCustom()
        rmse = get("warp_ep:scores:rmse")
        assert math.isnan(rmse) if i == 1 else rmse == scores[i]["rmse"]
        assert get("warp_ep:scores:ok") is scores[i]["ok"]
        assert get("warp_ep:instance_id") == iid
    peaks = stage.GetPrimAtPath("/World/instance_0007").GetAttribute("warp_ep:scores:peaks")
    assert list(peaks.Get()) == [1.0, 2.0]
    assert not stage.GetPrimAtPath("/World/instance_0005").HasAttribute("warp_ep:scores:peaks")


# ---- obstacles ------------------------------------------------------------------------------------

def test_obstacles_static_and_sampled(tmp_path, arm):
    n_frames = 30
    t, q = trajectories(arm, 2, n_frames)
    moving = np.tile(np.eye(4), (n_frames, 1, 1))
    angle = np.linspace(0, 1, n_frames)
    moving[:, 0, 0], moving[:, 0, 1] = np.cos(angle), -np.sin(angle)
    moving[:, 1, 0], moving[:, 1, 1] = np.sin(angle), np.cos(angle)
    moving[:, :3, 3] = np.stack([np.linspace(0, 0.3, n_frames), 0 * angle, 0 * angle], axis=1)
    static = np.eye(4)
    static[:3, 3] = (0.0, 0.0, 0.25)
    obstacles = [{"kind": "box", "name": "table", "center": (0.5, 0.0, -0.3),
                  "size": (0.4, 0.6, 0.02), "transform": static},
                 {"kind": "sphere", "name": "target", "center": (0.1, 0.0, 0.0), "radius": 0.02,
                  "transform": moving}]
    path = str(tmp_path / "obs.usda")
    info = export_usd(path, arm, t, q, obstacles=obstacles)
    stage = Usd.Stage.Open(path)
    spacing = np.array(info["spacing"])
    cache = UsdGeom.BBoxCache(Usd.TimeCode.Default(), [UsdGeom.Tokens.default_])
    box = cache.ComputeWorldBound(stage.GetPrimAtPath("/World/instance_0001/obstacles/table/geom"))
    rng = box.ComputeAlignedRange()
    centre = np.array([0.5, 0.0, -0.05]) + spacing
    np.testing.assert_allclose(np.array(rng.GetMin()), centre - (0.2, 0.3, 0.01), atol=TOL)
    np.testing.assert_allclose(np.array(rng.GetMax()), centre + (0.2, 0.3, 0.01), atol=TOL)
    target = UsdGeom.Xformable(stage.GetPrimAtPath("/World/instance_0001/obstacles/target/geom"))
    for f in (0, 13, n_frames - 1):
        m = np.array(target.ComputeLocalToWorldTransform(code_of(t[f], stage))).T
        want = moving[f] @ np.array([0.1, 0.0, 0.0, 1.0])
        np.testing.assert_allclose(m[:3, 3], want[:3] + spacing, atol=TOL)


# ---- bad inputs -----------------------------------------------------------------------------------

def _bad_cases(tmp_path, arm):
    t, q = trajectories(arm, 2, 10)
    t_nan = t.copy()
    t_nan[3] = np.nan
    t_flat = t.copy()
    t_flat[4] = t_flat[3]
    q_nan = q.copy()
    q_nan[1, 2, 0] = np.nan
    good = str(tmp_path / "out.usda")
    not_a_dir = tmp_path / "plain_file"
    not_a_dir.write_text("x")
    return {
        "q_dof": ("q", dict(path=good, t=t, q=q[..., :2])),
        "q_frames": ("q", dict(path=good, t=t, q=q[:, :9])),
        "q_2d": ("q", dict(path=good, t=t, q=q[0])),
        "q_nan": ("q", dict(path=good, t=t, q=q_nan, why="finite")),
        "t_nan": ("t", dict(path=good, t=t_nan, q=q, why="finite")),
        "t_not_increasing": ("t", dict(path=good, t=t_flat, q=q, why="increasing")),
        "t_2d": ("t", dict(path=good, t=t[None], q=q)),
        "missing_dir": ("path", dict(path=str(tmp_path / "nope" / "out.usda"), t=t, q=q,
                                     why="does not exist")),
        "parent_is_file": ("path", dict(path=str(not_a_dir / "out.usda"), t=t, q=q,
                                        why="does not exist")),
        "extension": ("path", dict(path=str(tmp_path / "out.txt"), t=t, q=q, why="extension")),
        "usdz": ("path", dict(path=str(tmp_path / "out.usdz"), t=t, q=q, why="extension")),
        "fps": ("fps", dict(path=good, t=t, q=q, fps=-5)),
        "ids": ("instance_ids", dict(path=good, t=t, q=q, instance_ids=[1, 1])),
        "params_len": ("params['K']", dict(path=good, t=t, q=q, params={"K": [1.0, 2, 3]})),
        "obstacle_kind": ("obstacles[0].kind", dict(path=good, t=t, q=q,
                                                    obstacles=[{"kind": "cone"}])),
        "obstacle_transform": ("obstacles[0].transform", dict(
            path=good, t=t, q=q, obstacles=[{"kind": "sphere", "radius": 0.1,
                                             "transform": np.zeros((3, 4, 4))}])),
    }


CASES = ["q_dof", "q_frames", "q_2d", "q_nan", "t_nan", "t_not_increasing", "t_2d",
         "missing_dir", "parent_is_file", "extension", "usdz", "fps", "ids", "params_len",
         "obstacle_kind", "obstacle_transform"]


@pytest.mark.parametrize("case", CASES)
def test_bad_inputs_raise_and_leave_nothing(tmp_path, arm, case):
    field, kwargs = _bad_cases(tmp_path, arm)[case]
    before = sorted(os.listdir(tmp_path))
    path = kwargs.pop("path")
    why = kwargs.pop("why", "")
    with pytest.raises(InputError) as err:
        export_usd(path, arm, kwargs.pop("t"), kwargs.pop("q"), **kwargs)
    assert err.value.field == field
    assert why in err.value.why
    assert field.split("[")[0].split(".")[0] in str(err.value)
    assert sorted(os.listdir(tmp_path)) == before
    assert not os.path.exists(path)


@pytest.mark.skipif(os.name != "posix" or os.geteuid() == 0, reason="root can write anywhere")
def test_read_only_directory(tmp_path, arm):
    t, q = trajectories(arm, 1, 5)
    ro = tmp_path / "ro"
    ro.mkdir()
    ro.chmod(0o500)
    try:
        with pytest.raises(InputError) as err:
            export_usd(ro / "x.usda", arm, t, q)
        assert err.value.field == "path"
        assert os.listdir(ro) == []
    finally:
        ro.chmod(0o700)


def test_failed_write_is_atomic(tmp_path, arm, monkeypatch):
    """A failure after the temp file is written keeps the old stage and removes the temp file."""
    t, q = trajectories(arm, 2, 10)
    path = str(tmp_path / "keep.usdc")
    export_usd(path, arm, t, q)
    old = open(path, "rb").read()

    def broken_replace(src, dst):
        assert os.path.exists(src)
        raise OSError("disk full")

    monkeypatch.setattr(ex.os, "replace", broken_replace)
    with pytest.raises(InputError) as err:
        export_usd(path, arm, t, q + 0.1)
    assert err.value.field == "path"
    assert os.listdir(tmp_path) == ["keep.usdc"]
    assert open(path, "rb").read() == old


def test_reexport_over_open_stage_is_seen(tmp_path, arm):
    t, q = trajectories(arm, 1, 10)
    path = str(tmp_path / "again.usdc")
    export_usd(path, arm, t, q)
    held = Usd.Stage.Open(path)  # keeps the old layer alive in the layer registry
    export_usd(path, arm, t, q + 0.2)
    _, pos = body_transforms(arm, q + 0.2)
    m = read_body_world_transform(path, 0, "wrist", t[4])
    np.testing.assert_allclose(m[:3, 3], pos[0, 4, 2], atol=TOL)
    assert held.GetPrimAtPath("/World/instance_0000").IsValid()


def test_read_helper_errors(tmp_path, arm):
    t, q = trajectories(arm, 1, 5)
    path = str(tmp_path / "r.usda")
    export_usd(path, arm, t, q)
    with pytest.raises(InputError):
        read_body_world_transform(path, 3, "elbow", 0.0)
    with pytest.raises(InputError):
        read_body_world_transform(path, 0, "knee", 0.0)
    with pytest.raises(InputError):
        read_body_world_transform(str(tmp_path / "missing.usda"), 0, "elbow", 0.0)


# ---- write-path benchmark (slow) ------------------------------------------------------------------

def _usd_api_export(path, model, t, q, spacing):
    """The alternative write path: one UsdAttribute.Set per sample (same body prims)."""
    from pxr import Vt

    stage = Usd.Stage.CreateNew(path)
    UsdGeom.SetStageUpAxis(stage, UsdGeom.Tokens.z)
    UsdGeom.SetStageMetersPerUnit(stage, 1.0)
    rate = (len(t) - 1) / (t[-1] - t[0])
    stage.SetTimeCodesPerSecond(rate)
    codes = [Usd.TimeCode(float(c)) for c in np.rint(t * rate)]
    stage.SetDefaultPrim(UsdGeom.Xform.Define(stage, "/World").GetPrim())
    attrs = {}
    for i in range(q.shape[0]):
        inst = UsdGeom.Xform.Define(stage, f"/World/instance_{i:04d}")
        inst.AddTranslateOp().Set(Gf.Vec3d(0.0, spacing * i, 0.0))
        for b, name in enumerate(model.body_names):
            body = UsdGeom.Xform.Define(stage, inst.GetPath().AppendChild(name))
            attrs[i, b] = body.AddTransformOp().GetAttr()
            cap = UsdGeom.Capsule.Define(stage, body.GetPath().AppendChild("capsule"))
            cap.CreateRadiusAttr(float(model.capsule_radius[b]))
    with Sdf.ChangeBlock():
        for i in range(q.shape[0]):
            rot, pos = body_transforms(model, q[i])
            mats = np.zeros(rot.shape[:-2] + (4, 4))
            mats[..., :3, :3] = np.swapaxes(rot, -1, -2)
            mats[..., 3, :3] = pos
            mats[..., 3, 3] = 1.0
            for b in range(model.n_bodies):
                attr = attrs[i, b]
                for c, m in zip(codes, Vt.Matrix4dArray.FromNumpy(mats[:, b].copy())):
                    attr.Set(m, c)
    stage.GetRootLayer().Save()


@pytest.mark.slow
def test_sdf_path_is_faster_than_usd_api(tmp_path, arm):
    """100 instances x 3 bodies x 2000 frames: the Sdf batch path beats per-sample Usd API."""
    t, q = trajectories(arm, 100, 2000)
    t0 = time.perf_counter()
    info = export_usd(str(tmp_path / "sdf.usdc"), arm, t, q)
    sdf = time.perf_counter() - t0
    t0 = time.perf_counter()
    _usd_api_export(str(tmp_path / "usd.usdc"), arm, t, q, info["spacing"][1])
    usd = time.perf_counter() - t0
    print(f"\nSdf batch path {sdf:.2f} s ({info['seconds']}), Usd API path {usd:.2f} s")
    assert sdf < usd
    sub = export_usd(str(tmp_path / "sub.usdc"), arm, t, q, fps=100)
    print(f"100 Hz subsampled: {sub['seconds']['total']:.2f} s, {sub['n_frames']} frames")
    assert sub["n_frames"] == 200
