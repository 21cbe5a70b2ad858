"""The drill's rear laser sensor in the twin: a hit only when the beam, cast from the emitter with
``mj_ray``, reaches the sensor geom first, so the drill body and hands occlude it."""

from __future__ import annotations

import mujoco
import numpy as np

from hardware.interface import Clock, SensorReading
from sim.scene import names

SOLID_GROUPS = np.array([1, 1, 1, 1, 0, 0], dtype=np.uint8)  # not the cut (negative-space) group


def cast_beam(model: mujoco.MjModel, data: mujoco.MjData, exclude_body: int = -1):
    """First solid geom the laser beam meets: (geom id or -1, distance from the emitter in m)."""
    site = model.site(names.LASER_SITE).id
    origin = data.site_xpos[site].copy()
    direction = data.site_xmat[site].reshape(3, 3)[:, 2].copy()
    geomid = np.zeros(1, dtype=np.int32)
    distance = mujoco.mj_ray(model, data, origin, direction, SOLID_GROUPS, 1, exclude_body, geomid)
    return int(geomid[0]), float(distance)


class SimDrillSensor:
    """``hardware.interface.DrillSensor``: reads whether the (on) laser lands on the sensor."""

    def __init__(self, model: mujoco.MjModel, data: mujoco.MjData, robot, clock: Clock) -> None:
        self.model, self.data, self.robot, self.clock = model, data, robot, clock
        self.sensor_geom = model.geom(names.SENSOR_GEOM).id
        self.robot_body = model.body("robot/emitter_link").id

    def read(self) -> SensorReading:
        hit = False
        if self.robot.laser_on:
            geom, _ = cast_beam(self.model, self.data, self.robot_body)
            hit = geom == self.sensor_geom
        return SensorReading(hit=hit, signal=1.0 if hit else 0.0, timestamp_s=self.clock.now_s())
