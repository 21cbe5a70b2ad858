import numpy as np
import pytest

from models import catalogue
from models.robot import LaserRobot


@pytest.fixture(scope="session")
def robot() -> LaserRobot:
    return catalogue.load_part("robots", "bartlab_4dof")


@pytest.fixture(scope="session")
def joint_samples(robot) -> np.ndarray:
    """(200, 4) seeded joint vectors uniform within the limits (mm, mm, rad, rad)."""
    lo, hi = np.array(list(robot.joint_limits().values())).T
    return np.random.default_rng(7).uniform(lo, hi, size=(200, 4))
