"""Robot parameters: the paper's Table 1 as defaults."""

from __future__ import annotations

from dataclasses import dataclass, asdict

import numpy as np


@dataclass(frozen=True)
class RobotParams:
    """The SINAR robot model (paper, section 3, Table 1).

    Attributes:
        n_sensors: sensor positions; each holds one distance and one colour sensor (17).
        fov_deg: the sensors are spread uniformly over ``[-fov/2, +fov/2]`` (180: -90..+90 deg).
        sensor_range: distance sensors saturate beyond this many d.u. (300).
        noise_std: standard deviation of the Gaussian noise added to a measured distance,
            in d.u., before normalising and clipping (the paper's N(0, 60)).
        noise_on_miss: also add noise when nothing is within range. Off by default: a
            saturated sensor reads exactly 1 ("nothing detected"), noise only on real echoes.
        colour_noise: probability that a colour sensor reports a random colour (0: none).
        max_turn_deg: the one actuator turns at most this much left or right per step (15).
        speed: distance moved per step, in d.u. The paper's "0.28 d.u." comes without a step
            length; 6 d.u. per step makes the robot cross its 300 d.u. sensor range in 50 steps,
            so that what it senses changes smoothly and it has tens of steps to react.
        radius: robot body radius in d.u. Distances are measured from the body's surface.
            15 d.u. (a 30 d.u. body) fits the corridors of E1-E4 with room to turn.
        capture_margin: a target is captured when the gap between the robot's body and the
            target's disc is at most this many d.u.
        contact_release: a contact episode (one collision) ends once the body is this far
            from every solid again; with 0, grazing a wall could count many collisions.
    """

    n_sensors: int = 17
    fov_deg: float = 180.0
    sensor_range: float = 300.0
    noise_std: float = 60.0
    noise_on_miss: bool = False
    colour_noise: float = 0.0
    max_turn_deg: float = 15.0
    speed: float = 6.0
    radius: float = 15.0
    capture_margin: float = 10.0
    contact_release: float = 3.0

    def __post_init__(self):
        if self.n_sensors < 1:
            raise ValueError(f"n_sensors must be at least 1, got {self.n_sensors}")
        for name in ("sensor_range", "speed", "radius", "max_turn_deg"):
            if not getattr(self, name) > 0:
                raise ValueError(f"{name} must be positive, got {getattr(self, name)}")
        if self.speed >= self.radius:
            raise ValueError(f"speed ({self.speed}) must be below the radius ({self.radius}) so a step cannot tunnel through a wall")
        if not (np.isfinite(self.noise_std) and self.noise_std >= 0) or not 0 <= self.colour_noise <= 1:
            raise ValueError(f"noise_std must be a finite number >= 0 (got {self.noise_std}) and colour_noise in [0, 1]")

    def sensor_angles_deg(self) -> np.ndarray:
        """Sensor bearings relative to the heading, left (positive) to right... in ascending order."""
        if self.n_sensors == 1:
            return np.zeros(1)
        half = self.fov_deg / 2
        return np.linspace(-half, half, self.n_sensors)

    def to_dict(self) -> dict:
        """Every field, JSON-ready (saved in recordings' metadata)."""
        return asdict(self)

    @classmethod
    def from_overrides(cls, overrides: dict | None = None) -> "RobotParams":
        """The defaults with ``overrides`` (field name -> value) applied; None or {} gives
        ``RobotParams()``. Raises ValueError naming an unknown field."""
        unknown = sorted(set(overrides or {}) - set(cls.__dataclass_fields__))
        if unknown:
            raise ValueError(f"unknown robot parameter {unknown[0]!r}; known: {', '.join(cls.__dataclass_fields__)}")
        return cls(**dict(overrides or {}))


#: Colour sensor codes: what a ray reports about the nearest thing it hits within range.
COLOUR_NONE = 0.0
COLOUR_BLUE = -1.0    # walls and obstacles
COLOUR_YELLOW = 1.0   # targets
