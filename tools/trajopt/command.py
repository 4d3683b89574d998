"""The jump command: 5 parameters, and the world geometry they imply.

World frame ("obstacle frame"): z up, x along the obstacle's normal (the direction of the jump),
origin on the ground under the robot's starting centre of mass. The obstacle is a box spanning
x in [distance, distance + OBSTACLE_DEPTH], |y| <= OBSTACLE_HALF_WIDTH, z in [0, height]
(height 0: no obstacle). The landing zone is a square of half side ``LANDING_TOL`` around
(jump, 0) for the centre of mass, with the heading within ``YAW_TOL`` of ``final_yaw``.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

OBSTACLE_DEPTH = 0.08  # m, along x
OBSTACLE_HALF_WIDTH = 1.0  # m, along y (a wall-like hurdle: it cannot be walked around)
LANDING_TOL = 0.12  # m, half side of the landing square for the CoM (x and y)
YAW_TOL = 0.35  # rad, heading tolerance at landing
HIND_FOOT_CLEARANCE = 0.30  # m: the landing CoM must be this far past the obstacle's far face (hind feet land behind the CoM)

# name: (low, high, unit, meaning)
RANGES = {
    "distance": (0.32, 0.45, "m", "start CoM to the obstacle's near face, along x (the front feet stand 0.19 m ahead of the CoM)"),
    "yaw": (-0.3, 0.3, "rad", "start heading relative to the obstacle normal (+x)"),
    "height": (0.0, 0.08, "m", "obstacle height (0 = no obstacle)"),
    "jump": (0.3, 0.9, "m", "CoM displacement along x from start to landing"),
    "final_yaw": (-0.3, 0.3, "rad", "landing heading relative to the obstacle normal"),
}


@dataclass(frozen=True)
class JumpCommand:
    distance: float = 0.35
    yaw: float = 0.0
    height: float = 0.05
    jump: float = 0.75
    final_yaw: float = 0.0

    def validate(self) -> JumpCommand:
        for name, (lo, hi, unit, meaning) in RANGES.items():
            v = getattr(self, name)
            if not lo <= v <= hi:
                raise ValueError(f"jump command {name}={v} {unit} outside [{lo}, {hi}] ({meaning})")
        if self.height > 0 and self.jump < self.obstacle_far + HIND_FOOT_CLEARANCE:
            raise ValueError(
                f"jump command: jump={self.jump} m lands the hind feet on the obstacle; need jump >= "
                f"distance + {OBSTACLE_DEPTH} + {HIND_FOOT_CLEARANCE} = {self.obstacle_far + HIND_FOOT_CLEARANCE:.3f} m")
        return self

    @property
    def has_obstacle(self) -> bool:
        return self.height > 0

    @property
    def obstacle_near(self) -> float:
        return self.distance

    @property
    def obstacle_far(self) -> float:
        return self.distance + OBSTACLE_DEPTH

    def obstacle_box(self) -> tuple[tuple[float, float], tuple[float, float], tuple[float, float]]:
        """((x0, x1), (y0, y1), (z0, z1)) of the obstacle, m."""
        return ((self.obstacle_near, self.obstacle_far), (-OBSTACLE_HALF_WIDTH, OBSTACLE_HALF_WIDTH), (0.0, self.height))

    def landing_target(self) -> tuple[float, float]:
        return (self.jump, 0.0)

    def as_dict(self) -> dict[str, float]:
        return asdict(self)
