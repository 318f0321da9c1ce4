"""The paper's performance measure."""

from __future__ import annotations

import numpy as np


def nmse(y_desired: np.ndarray, y: np.ndarray, *, per_output: bool = False) -> float | np.ndarray:
    """Normalised mean square error, eq. (5): NMSE = <(y_d - y)^2> / var(y_d).

    Parameters
    ----------
    y_desired, y : array of shape (T,) or (T, O)
        Desired and produced outputs; same shape.
    per_output : bool
        If True return one NMSE per output column (shape (O,)); otherwise (default) the mean of
        the per-output values, as a float.

    Notes
    -----
    The mean and the variance are over time (axis 0); the variance is the population variance
    (``ddof=0``). A constant desired output gives ``inf`` (or ``nan`` if the error is also 0).
    """
    y_desired = np.asarray(y_desired, dtype=np.float64)
    y = np.asarray(y, dtype=np.float64)
    if y_desired.shape != y.shape:
        raise ValueError(f"y_desired and y must have the same shape, got {y_desired.shape} and {y.shape}")
    if y_desired.ndim not in (1, 2) or y_desired.shape[0] == 0:
        raise ValueError(f"expected arrays of shape (T,) or (T, O) with T >= 1, got {y_desired.shape}")
    squared_error = np.mean((y_desired - y) ** 2, axis=0)
    variance = np.var(y_desired, axis=0)
    with np.errstate(divide="ignore", invalid="ignore"):
        values = np.atleast_1d(squared_error / variance)
    return values if per_output else float(np.mean(values))


class RollingNMSE:
    """NMSE (eq. 5) over the last ``window`` pairs (desired, produced) of a running stream.

    ``add(desired, produced)`` is O(1); ``value()`` computes the NMSE over the pairs in the window
    (all of them while fewer than ``window`` were added): nan with fewer than 2 pairs, inf when
    the desired values in the window are all equal and the error is not 0.
    """

    def __init__(self, window: int = 1000) -> None:
        if not isinstance(window, int) or window < 2:
            raise ValueError(f"window must be an integer >= 2, got {window!r}")
        self.window = window
        self._desired = np.zeros(window)
        self._produced = np.zeros(window)
        self.count = 0  # pairs added in total

    def add(self, desired: float, produced: float) -> None:
        slot = self.count % self.window
        self._desired[slot] = desired
        self._produced[slot] = produced
        self.count += 1

    def value(self) -> float:
        filled = min(self.count, self.window)
        if filled < 2:
            return float("nan")
        return nmse(self._desired[:filled], self._produced[:filled])

    def clear(self) -> None:
        self.count = 0
