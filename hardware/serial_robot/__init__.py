"""The serial laser robot: the driver (``driver``), its transactions (``link``) and heartbeat."""

from hardware.serial_robot.driver import SerialRobot, check_joint_targets
from hardware.serial_robot.link import Link, LinkStats

__all__ = ["Link", "LinkStats", "SerialRobot", "check_joint_targets"]
