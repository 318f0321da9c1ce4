"""Ridge regression readout with an unregularised bias, by streaming accumulation.

The readout is y = W_out x + b_out (eq. 4 of the paper). With n samples (rows of X, Y) the
weights minimise

    (1/n) * sum_t ||y_d(t) - W_out x(t) - b_out||^2  +  ridge * ||W_out||_F^2,

i.e. the ridge is *per sample*: the same value regularises a 1,000-step and a 300,000-step run
equally. The bias b_out is not regularised. Only XᵀX, Xᵀ1, XᵀY, 1ᵀY, YᵀY and n are kept
(float64), so memory does not depend on the number of samples; the solve is one symmetric
positive-definite system of size N + 1 (``scipy.linalg.solve(assume_a="pos")``).
"""

from __future__ import annotations

import warnings
from typing import Sequence

import numpy as np
import scipy.linalg


class RidgeAccumulator:
    """Sufficient statistics of a ridge regression, updated a chunk of rows at a time.

    Parameters
    ----------
    n_features : int
        Number of columns of X (reservoir units N).
    n_outputs : int
        Number of columns of Y.
    """

    def __init__(self, n_features: int, n_outputs: int) -> None:
        self.n_features = n_features
        self.n_outputs = n_outputs
        self.xtx = np.zeros((n_features, n_features))
        self.x_sum = np.zeros(n_features)
        self.xty = np.zeros((n_features, n_outputs))
        self.y_sum = np.zeros(n_outputs)
        self.y_squares = np.zeros(n_outputs)
        self.count = 0

    def add(self, X: np.ndarray, Y: np.ndarray) -> None:
        """Accumulate rows X (n, N) and targets Y (n, O), converted to float64."""
        X = np.asarray(X, dtype=np.float64)
        Y = np.asarray(Y, dtype=np.float64)
        if X.ndim != 2 or X.shape[1] != self.n_features:
            raise ValueError(f"X must have shape (n, {self.n_features}), got {X.shape}")
        if Y.shape != (X.shape[0], self.n_outputs):
            raise ValueError(f"Y must have shape ({X.shape[0]}, {self.n_outputs}), got {Y.shape}")
        self.xtx += X.T @ X
        self.x_sum += X.sum(axis=0)
        self.xty += X.T @ Y
        self.y_sum += Y.sum(axis=0)
        self.y_squares += np.einsum("ij,ij->j", Y, Y)
        self.count += X.shape[0]

    @classmethod
    def merged(cls, accumulators: "Sequence[RidgeAccumulator]") -> "RidgeAccumulator":
        """One accumulator holding the samples of all of ``accumulators`` (a new object): the
        statistics are sums, so this equals adding every row to one accumulator."""
        if not accumulators:
            raise ValueError("merged() needs at least one accumulator")
        first = accumulators[0]
        out = cls(first.n_features, first.n_outputs)
        for other in accumulators:
            if (other.n_features, other.n_outputs) != (first.n_features, first.n_outputs):
                raise ValueError(f"cannot merge accumulators of shapes ({first.n_features}, {first.n_outputs}) "
                                 f"and ({other.n_features}, {other.n_outputs})")
            out.xtx += other.xtx
            out.x_sum += other.x_sum
            out.xty += other.xty
            out.y_sum += other.y_sum
            out.y_squares += other.y_squares
            out.count += other.count
        return out

    def select(self, columns: "Sequence[int]") -> "RidgeAccumulator":
        """The statistics of the same samples with only the target columns ``columns`` (a new
        object): a regression of those outputs alone."""
        columns = list(columns)
        if not columns or not all(0 <= c < self.n_outputs for c in columns):
            raise ValueError(f"columns must be a non-empty list of indices below {self.n_outputs}, got {columns}")
        out = RidgeAccumulator(self.n_features, len(columns))
        out.xtx, out.x_sum, out.count = self.xtx.copy(), self.x_sum.copy(), self.count
        out.xty = self.xty[:, columns].copy()
        out.y_sum, out.y_squares = self.y_sum[columns].copy(), self.y_squares[columns].copy()
        return out

    def solve(self, ridge: float) -> tuple[np.ndarray, np.ndarray]:
        """Return (W_out (O, N), b_out (O,)) minimising the per-sample ridge objective.

        Solves [[XᵀX + n·ridge·I, Xᵀ1], [1ᵀX, n]] [W_outᵀ; b_outᵀ] = [XᵀY; 1ᵀY]. If the
        system is not numerically positive definite (ridge 0 and collinear states), falls
        back to the minimum-norm least-squares solution of the same system.
        """
        if self.count == 0:
            raise ValueError("no training samples were accumulated")
        if not (np.isfinite(ridge) and ridge >= 0):
            raise ValueError(f"ridge must be a finite number >= 0, got {ridge!r}")
        A, B = self._normal_equations(ridge)
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", scipy.linalg.LinAlgWarning)
                solution = scipy.linalg.solve(A, B, assume_a="pos")
        except np.linalg.LinAlgError:
            solution = scipy.linalg.lstsq(A, B)[0]
        return solution[:-1].T.copy(), solution[-1].copy()

    def nmse(self, W_out: np.ndarray, b_out: np.ndarray) -> np.ndarray:
        """Per-output NMSE (eq. 5) of the readout on the accumulated samples.

        Computed from the statistics alone: SSE = YᵀY - 2 wᵀ[XᵀY; 1ᵀY] + wᵀ A w with the
        unregularised A, divided by n·var(Y) (population variance). Outputs with zero variance
        give inf (or nan when the error is also zero).
        """
        A, B = self._normal_equations(0.0)
        w = np.vstack([W_out.T, b_out[None, :]])
        sse = self.y_squares - 2 * np.einsum("ij,ij->j", w, B) + np.einsum("ij,ij->j", w, A @ w)
        sse = np.maximum(sse, 0.0)
        variance_times_n = self.y_squares - self.y_sum ** 2 / self.count
        with np.errstate(divide="ignore", invalid="ignore"):
            return sse / variance_times_n

    def _normal_equations(self, ridge: float) -> tuple[np.ndarray, np.ndarray]:
        n = self.n_features
        A = np.empty((n + 1, n + 1))
        A[:n, :n] = self.xtx
        A[:n, n] = self.x_sum
        A[n, :n] = self.x_sum
        A[n, n] = self.count
        A[np.arange(n), np.arange(n)] += self.count * ridge
        B = np.vstack([self.xty, self.y_sum[None, :]])
        return A, B
