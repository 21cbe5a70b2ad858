"""Every catalogued scene compiles, steps cleanly and drives its robot through the joint range."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from models.scenario import SCENES_DIR, load_scenario
from sim.scene import build_scene, names

SCENES = sorted(SCENES_DIR.glob("*.toml"))
SETTLE_TOL = {"slide": 1e-4, "hinge": 2e-3}  # m, rad after the last target is held


def _warnings(data: mujoco.MjData) -> dict[str, int]:
    return {
        mujoco.mjtWarning(i).name: int(data.warning[i].number)
        for i in range(mujoco.mjtWarning.mjNWARNING)
        if data.warning[i].number
    }


@pytest.fixture(scope="module", params=SCENES, ids=lambda p: p.stem)
def scene(request):
    return build_scene(load_scenario(request.param))


def test_scene_drives_robot_through_its_range_for_one_second(scene):
    model, data = scene.model, scene.make_data()
    actuators = [model.actuator(names.servo(j)) for j in names.ROBOT_JOINTS]
    lo = np.array([a.ctrlrange[0] for a in actuators])
    hi = np.array([a.ctrlrange[1] for a in actuators])
    steps = round(1.0 / model.opt.timestep)
    for step in range(steps):
        phase = min(step / (0.7 * steps), 1.0)  # sweep lo -> hi in 0.7 s, then hold
        for act, target in zip(actuators, lo + phase * (hi - lo), strict=True):
            data.ctrl[act.id] = target
        mujoco.mj_step(model, data)
    assert _warnings(data) == {}
    assert np.isfinite(data.qpos).all()
    for joint, target in zip(names.ROBOT_JOINTS, hi, strict=True):
        j = model.joint(joint)
        kind = "slide" if j.type[0] == mujoco.mjtJoint.mjJNT_SLIDE else "hinge"
        assert data.qpos[j.qposadr[0]] == pytest.approx(target, abs=SETTLE_TOL[kind]), joint


def test_scene_holds_still_in_its_initial_state(scene):
    model, data = scene.model, scene.make_data()
    start = data.qpos.copy()
    for _ in range(250):
        mujoco.mj_step(model, data)
    assert _warnings(data) == {}
    np.testing.assert_allclose(data.qpos, start, atol=1e-6)


def test_exported_mjcf_reloads_with_the_same_structure(scene, tmp_path):
    path = tmp_path / "scene.xml"
    path.write_text(scene.to_xml())
    reloaded = mujoco.MjModel.from_xml_path(str(path))
    for attr in ("nbody", "ngeom", "njnt", "nu", "ncam", "nsite", "nkey"):
        assert getattr(reloaded, attr) == getattr(scene.model, attr), attr
    np.testing.assert_allclose(reloaded.geom_size, scene.model.geom_size, rtol=1e-5)  # printed


def test_every_element_has_a_unique_name(scene):
    model = scene.model
    kinds = {
        "body": (model.nbody, mujoco.mjtObj.mjOBJ_BODY),
        "joint": (model.njnt, mujoco.mjtObj.mjOBJ_JOINT),
        "geom": (model.ngeom, mujoco.mjtObj.mjOBJ_GEOM),
        "site": (model.nsite, mujoco.mjtObj.mjOBJ_SITE),
        "camera": (model.ncam, mujoco.mjtObj.mjOBJ_CAMERA),
        "actuator": (model.nu, mujoco.mjtObj.mjOBJ_ACTUATOR),
        "light": (model.nlight, mujoco.mjtObj.mjOBJ_LIGHT),
    }
    for kind, (count, obj) in kinds.items():
        found = [mujoco.mj_id2name(model, obj, i) for i in range(count)]
        if kind == "body":
            found = found[1:]  # the world body is MuJoCo's own
        assert all(found), f"an unnamed {kind}"
        assert len(set(found)) == len(found), f"duplicate {kind} names"


def test_a_scene_takes_the_parts_it_is_given():
    """Another nail than the scenario's design, passed in (the adversarial ``other_nail``)."""
    from dataclasses import replace

    from models.scenario import parts

    scenario = load_scenario()
    default = parts(scenario)
    thin = replace(default.nail, diameter_mm=9.0)
    scene = build_scene(scenario, replace(default, nail=thin))
    assert scene.parts.nail is thin and build_scene(scenario).parts.nail == default.nail
    assert scene.model.nbody == build_scene(scenario).model.nbody
