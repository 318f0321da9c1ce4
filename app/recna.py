"""RECNA: an echo state network that drives the robot (34 sensor inputs -> one turn)."""

from __future__ import annotations

import numpy as np

from sim import Events, Observation


class RecnaController:
    """Drive the robot with a trained reservoir.

    Each step the input ``u`` is the 17 sensed distances then the 17 colours (as the teacher
    saw them while it was recorded); the output, the readout ``y = W_out x + b_out``, is the
    turn in degrees, clipped to ``[-max_turn, +max_turn]``. Implements :class:`sim.Controller`.
    """

    def __init__(self, esn, *, name: str = "RECNA", max_turn: float = 15.0):
        self.esn = esn
        self.name = name
        self.max_turn = float(max_turn)
        self._u = np.zeros(esn.input_dim, dtype=esn.dtype if hasattr(esn, "dtype") else np.float32)
        self._n = esn.input_dim // 2

    def reset(self) -> None:
        self.esn.reset()

    def act(self, observation: Observation, events: Events) -> float:
        u = self._u
        u[: self._n] = observation.distance
        u[self._n:] = observation.colour
        y = self.esn.step(u)
        turn = float(y) if np.ndim(y) == 0 else float(y[0])
        return min(max(turn, -self.max_turn), self.max_turn)

    @property
    def reservoir_state(self) -> np.ndarray:
        """The current reservoir activations (a copy), e.g. for plotting units."""
        return self.esn.state
