"""What every run in the twin does: the set-up before the patient (``carm_calibration``,
``registration``, ``tool_curve``, kept per process by ``setup``), the recovery methods
(``methods``: the one list and the one adapter to navigation's recovery), and one closed-loop
procedure (``twin``, ``oracle``, ``surgeon``, ``scoring``, ``trial``)."""
