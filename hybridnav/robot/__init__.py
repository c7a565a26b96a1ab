"""The robot: a Khepera-class differential-drive body with 8 IR proximity sensors."""

from hybridnav.robot.spec import RobotSpec

__all__ = ["RobotSpec"]
