"""The robot and the training world packed for the compiled §3.1 loops."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from hybridnav.errors import HybridNavError
from hybridnav.robot.spec import RobotSpec
from hybridnav.signals import FloatArray
from hybridnav.world.geometry import solid_geometry
from hybridnav.world.model import World


@dataclass(frozen=True, slots=True)
class Arena:
    """What the compiled loops need of the robot and the training world."""

    robot: FloatArray
    sensing_noise: FloatArray
    segments: FloatArray
    circles: FloatArray
    n_ir: int
    substep_ms: int
    chunk_ms: int
    chunks_per_step: int

    @classmethod
    def of(
        cls,
        robot: RobotSpec,
        world: World,
        substep_ms: int,
        contact: str,
        reach_period_ms: int,
        avoid_period_ms: int,
    ) -> Arena:
        """Pack ``robot`` and ``world`` for the kinematic model the loops share with the backend."""
        from hybridnav.sim.kinematic import packed_robot

        if world.moving_obstacles:
            raise HybridNavError(
                f"{world.source}: the training world must not have moving obstacles"
            )
        if reach_period_ms % avoid_period_ms or avoid_period_ms % substep_ms:
            raise HybridNavError(
                f"runtime.reach_period_ms={reach_period_ms} must be a multiple of "
                f"runtime.avoid_period_ms={avoid_period_ms}, a multiple of sim.substep_ms={substep_ms}"
            )
        geometry = solid_geometry(world)
        noise = robot.noise_scale()
        return cls(
            robot=packed_robot(robot, contact),
            sensing_noise=np.array(
                [
                    noise * robot.checkpoint_direction_noise_rad,
                    noise * robot.checkpoint_distance_noise_rel,
                ]
            ),
            segments=np.ascontiguousarray(geometry.segments[:, :4]),
            circles=np.ascontiguousarray(geometry.circles[:, :3]),
            n_ir=robot.n_ir,
            substep_ms=substep_ms,
            chunk_ms=avoid_period_ms,
            chunks_per_step=reach_period_ms // avoid_period_ms,
        )

    @property
    def reach_period_ms(self) -> int:
        """The target-reaching tick: one training step."""
        return self.chunks_per_step * self.chunk_ms
