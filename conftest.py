"""For the whole test suite: headless rendering (EGL) unless the environment says otherwise;
it must be set before anything imports mujoco.

Under pytest-xdist (``-n 2 --dist loadfile`` in pyproject.toml) each test file goes to one
worker whole, so that its module fixtures are computed once; the files that share a process-kept
set-up go to one worker together (:data:`SHARED`), and the longest units are handed out first so
that the workers end together.
"""

import os
from pathlib import Path

import pytest

os.environ.setdefault("MUJOCO_GL", "egl")
if "PYTEST_XDIST_WORKER" in os.environ:
    # two test processes on two cores: numba's parallel loops (the DRR, the detector's blur;
    # their answers do not depend on the thread count) one thread each, as a sweep's workers
    os.environ.setdefault("NUMBA_NUM_THREADS", "1")

ROOT = Path(__file__).parent

# Files that need the same set-up kept by the process (``sim.procedure.setup``): in one worker,
# it is computed once.
SHARED = {
    # the blur the C-arm calibration measures on the no-distortion default scenario (8 plate
    # shots calibrated: ~8 s)
    "recovery-blur": (
        "tests/navigation/recovery/test_model.py",
        "tests/navigation/recovery/test_twoshot.py",
        "tests/sim/experiments/test_experiment_cli.py",
        "tests/sim/experiments/test_bench_recovery.py",
    ),
}

# The longest units (a file, or a group of SHARED), longest first (--durations on the 2-core
# machine); the rest follow in collection order.
LONGEST = (
    "recovery-blur",
    "tests/sim/sweep/test_sweep.py",
    "tests/navigation/calibration/test_procedure.py",
    "tests/sim/procedure/test_trial.py",
    "tests/sim/ir/test_windows.py",
    "tests/navigation/tracking/test_tracker.py",
    "tests/sim/procedure/test_serial_run.py",
    "tests/sim/test_cli.py",
    "tests/sim/procedure/test_reproducible_run.py",
    "tests/sim/procedure/test_igtl_feed.py",
    "tests/sim/xray/test_render.py",
    "tests/navigation/calibration/test_blur.py",
    "tests/navigation/recovery/test_toolcurve.py",
    "tests/models/test_nail.py",
)


def _unit(path: str) -> str:
    """The work unit of a test file (its path from the root): its SHARED group, or itself."""
    return next((group for group, files in SHARED.items() if path in files), path)


@pytest.hookimpl(tryfirst=True, optionalhook=True)
def pytest_xdist_make_scheduler(config: pytest.Config, log):
    """``--dist loadfile`` with the files of a SHARED group as one unit."""
    if config.getvalue("dist") != "loadfile":
        return None
    from xdist.scheduler import LoadFileScheduling

    class SharedFileScheduling(LoadFileScheduling):
        def _split_scope(self, nodeid: str) -> str:
            return _unit(super()._split_scope(nodeid))

    return SharedFileScheduling(config, log)


def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    """On an xdist worker: the LONGEST units first (the controller hands them out in this order,
    as ``--no-loadscope-reorder`` asks), each unit's tests together in their collection order."""
    if not hasattr(config, "workerinput"):
        return
    rank = {unit: i for i, unit in enumerate(LONGEST)}
    order = {id(item): i for i, item in enumerate(items)}

    def key(item: pytest.Item) -> tuple[int, int]:
        unit = _unit(item.path.relative_to(ROOT).as_posix())
        return rank.get(unit, len(rank)), order[id(item)]

    items.sort(key=key)
