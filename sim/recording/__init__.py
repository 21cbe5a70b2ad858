"""Rerun recordings of a trial (``distalnav run --rerun`` writes ``DIR/run.rrd``).

:func:`record_trial` writes one ``TrialResult`` as an ``.rrd`` file with a default blueprint.
View it with ``rerun DIR/run.rrd`` (the ``rerun`` CLI of the ``rerun-sdk`` package, 0.41).

Frames and units: everything spatial is in the twin's ``world`` frame (see docs/conventions.md)
in **millimetres**, +z up; the X-ray image and its overlays are in pixels; time is the
``sim_time`` timeline (seconds of simulated time, a duration).

What is recorded (entity paths in :mod:`sim.recording.paths`):

- ``world/scene/...``: the MuJoCo body tree with every visible geom as a Rerun primitive (boxes,
  cylinders, capsules, ellipsoids; the soft tissue translucent), the markers' LEDs as points,
  and each moving body's pose per controller cycle (:mod:`~sim.recording.geoms`);
- ``world/xray``: each shot on a pinhole at the C-arm's true pose when it was taken, with the
  true and recovered hole centres and axes and any detections drawn on it
  (:mod:`~sim.recording.shots`);
- true (green), recovered (orange) and targeted (cyan) hole axes, the laser beam and its dot
  while the laser is on, and the drilled axes (:mod:`~sim.recording.axes`);
- time series of the controller's beam residual and the beam's true error, laser on/off,
  compute time, the controller's state and log, and the report (:mod:`~sim.recording.series`).
"""

from sim.recording.record import record_trial

__all__ = ["record_trial"]
