"""Build the MuJoCo model of a scenario from the catalogue parts.

Physics is kinematic in spirit: contacts and gravity are off (nothing in the procedure is decided
by contact, and the real robot's and C-arm's servos hold their own weight), the robot and the C-arm
move on position servos with real settle times, and the leg, drill and calibration plate are mocap
bodies the twin places.  The ``initial`` keyframe holds the scenario's
joint values, so the exported MJCF opens in the MuJoCo viewer in the scenario's state.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from models.scenario import Scenario, ScenarioParts
from models.scenario import parts as load_parts
from sim.scene import names
from sim.scene.carm import add_carm
from sim.scene.leg import add_leg
from sim.scene.materials import add_materials
from sim.scene.robot import add_robot
from sim.scene.shapes import GEOM, add_shape, look_at, translation
from sim.scene.shapes import add_camera as add_pinhole_camera
from sim.scene.target import add_target
from sim.scene.tools import add_drill, add_plate
from sim.scene.tracker import add_tracker
from sim.units import m_from_mm

TIMESTEP_S = 0.002
INITIAL_KEY = "initial"


@dataclass(frozen=True)
class Scene:
    """A compiled scene: the spec it came from, the model, and what it was built from."""

    spec: mujoco.MjSpec
    model: mujoco.MjModel
    scenario: Scenario
    parts: ScenarioParts

    def make_data(self) -> mujoco.MjData:
        """Fresh data in the scenario's initial state, forward kinematics done."""
        data = mujoco.MjData(self.model)
        mujoco.mj_resetDataKeyframe(self.model, data, self.model.key(INITIAL_KEY).id)
        mujoco.mj_forward(self.model, data)
        return data

    def to_xml(self) -> str:
        return self.spec.to_xml()


def build_scene(scenario: Scenario, parts: ScenarioParts | None = None) -> Scene:
    """Assemble and compile the scene of ``scenario``.

    ``parts`` are its catalogue parts, loaded by :func:`models.scenario.parts` when not given; a
    caller passes others to image a scene the scenario does not name (e.g. another nail:
    ``replace(parts(scenario), nail=other)``).
    """
    p = load_parts(scenario) if parts is None else parts
    spec = _new_spec(scenario.name)
    _add_room(spec)
    add_leg(
        spec.worldbody,
        scenario.leg,
        scenario.leg.thigh,
        p.femur,
        p.nail,
        scenario.nail.deformation,
        p.markers["bone"],
    )
    add_carm(spec, scenario.carm, p.carm, p.markers["carm"])
    add_tracker(spec, scenario.tracker, p.stereo_camera)
    add_robot(spec, scenario.robot, p.robot, p.markers["robot"])
    add_drill(spec, p.drill, scenario.drill.position_mm)
    add_plate(spec, p.plate, p.markers["plate"], scenario.plate.position_mm)
    add_target(spec)
    model = spec.compile()
    _add_initial_key(spec, model, scenario)
    return Scene(spec=spec, model=spec.compile(), scenario=scenario, parts=p)


def _new_spec(name: str) -> mujoco.MjSpec:
    spec = mujoco.MjSpec()
    spec.modelname = f"distalnav_{name}"
    spec.compiler.degree = False  # every angle handed to the spec is in radians
    spec.option.timestep = TIMESTEP_S
    spec.option.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    spec.option.disableflags |= mujoco.mjtDisableBit.mjDSBL_CONTACT
    spec.option.disableflags |= mujoco.mjtDisableBit.mjDSBL_GRAVITY
    spec.visual.global_.offwidth = 1280
    spec.visual.global_.offheight = 1024
    add_materials(spec)
    return spec


def _add_room(spec: mujoco.MjSpec) -> None:
    world = spec.worldbody
    world.add_geom(name="floor", type=GEOM.mjGEOM_PLANE, size=[3.0, 3.0, 0.1], material="floor")
    add_shape(
        world,
        "table/top",
        GEOM.mjGEOM_BOX,
        translation([500.0, 0.0, 800.0]),
        [900.0, 300.0, 20.0],
        "carbon_fibre",
    )
    add_shape(
        world,
        "table/column",
        GEOM.mjGEOM_BOX,
        translation([700.0, 0.0, 390.0]),
        [120.0, 120.0, 390.0],
        "painted_steel",
    )
    for i, pos in enumerate(([0.0, -1500.0, 3000.0], [1500.0, 1000.0, 3000.0])):
        light = world.add_light(name=f"light_{i}", pos=m_from_mm(np.array(pos)))
        light.dir = -np.asarray(pos) / np.linalg.norm(pos)
    overview = look_at([1700.0, -2200.0, 2000.0], [150.0, -300.0, 850.0])
    add_pinhole_camera(
        world,
        names.OVERVIEW_CAMERA,
        overview,
        resolution=(1280, 960),
        focal_mm=(20.0, 20.0),
        sensor_mm=(25.6, 19.2),
    )


def _add_initial_key(spec: mujoco.MjSpec, model: mujoco.MjModel, scenario: Scenario) -> None:
    """Keyframe with the scenario's joint values and mocap poses (from the compiled defaults)."""
    qpos = model.qpos0.copy()
    ctrl = np.zeros(model.nu)
    values = {
        names.CARM_SLIDE: m_from_mm(scenario.carm.slide_mm),
        names.CARM_ANGULAR: np.radians(scenario.carm.angular_deg),
        names.CARM_ORBITAL: np.radians(scenario.carm.orbital_deg),
    }
    j1, j2, j3, j4 = scenario.robot.initial_joints
    values.update(
        zip(
            names.ROBOT_JOINTS,
            (m_from_mm(j1), m_from_mm(j2), np.radians(j3), np.radians(j4)),
            strict=True,
        )
    )
    for joint, value in values.items():
        qpos[model.joint(joint).qposadr[0]] = value
        ctrl[model.actuator(names.servo(joint)).id] = value
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    spec.add_key(
        name=INITIAL_KEY,
        qpos=qpos,
        ctrl=ctrl,
        mpos=data.mocap_pos.ravel(),
        mquat=data.mocap_quat.ravel(),
    )
