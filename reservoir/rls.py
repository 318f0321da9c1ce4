"""Recursive least squares (RLS): a linear readout learned one sample at a time.

With z = [x; 1] (the state with a constant 1 appended for the bias), the readout y = w z, the
inverse correlation matrix P (float64, (N+1) x (N+1)) and the forgetting factor lam, one update
toward the target y_d is::

    y_prior = w z                      (the output before this update)
    k = P z / (lam + zᵀ P z)           (the gain)
    w <- w + (y_d - y_prior) kᵀ
    P <- (P - P z zᵀ P / (lam + zᵀ P z)) / lam

started from w = 0 and P = initial_scale * I. With lam = 1 the readout after n updates is
exactly the ridge regression on those n samples with the absolute regulariser
delta = 1 / initial_scale on every coefficient, the bias included:
w = Yᵀ Z (Zᵀ Z + delta I)⁻¹. P is stored as its upper triangle, row after row (half the
memory a step reads and writes), so it is symmetric by construction; float64 keeps it positive
definite over millions of updates (tests/test_rls.py runs 1,000,000). The rank-one term is
applied lazily, in the same pass over P as the next step's P z, so a step reads and writes the
triangle once.

With lam < 1 the old samples' weight decays as lam^age, and P grows as 1/lam a step in any
direction the states do not excite ("covariance wind-up": reservoir states span few directions,
and 0.9995 ** -1,000,000 overflows). So a step divides by less than lam where dividing by lam
would lift P's trace above its start, initial_scale * (N + 1): by just enough to keep the trace
there (a constant-trace bound). P stays bounded, and while the bound does not bind the readout
is exactly the exponentially weighted ridge fit. The price: with states that leave most
directions unexcited (a reservoir's), the bound binds and the effective forgetting is weaker
than lam.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit


@dataclass(frozen=True, kw_only=True)
class RLSParams:
    """The two settings of an RLS readout.

    Attributes:
        forgetting: lam in (0, 1]: each update multiplies the weight of all earlier samples by
            lam (1.0: no forgetting, the readout is the ridge fit on everything seen).
        initial_scale: P starts as initial_scale * I, i.e. a ridge of 1 / initial_scale on
            every coefficient. The default 30 gives about the regularisation of ``ESN.fit``'s
            per-sample ridge 1e-6 over a 30,000-step demonstration (1e-6 * 30,000 = 0.03).
    """

    forgetting: float = 1.0
    initial_scale: float = 30.0

    def __post_init__(self) -> None:
        if not (isinstance(self.forgetting, (int, float)) and 0 < self.forgetting <= 1):
            raise ValueError(f"forgetting must be in (0, 1], got {self.forgetting!r}")
        if not (isinstance(self.initial_scale, (int, float)) and math.isfinite(self.initial_scale)
                and self.initial_scale > 0):
            raise ValueError(f"initial_scale must be a finite number > 0, got {self.initial_scale!r}")

    @property
    def ridge(self) -> float:
        """The absolute regulariser delta = 1 / initial_scale the readout is equivalent to."""
        return 1.0 / self.initial_scale


class RLSReadout:
    """A readout y = W_out x + b_out learned online by RLS (module docstring for the equations).

    Args:
        n_features: the state size N (a reservoir's units).
        n_outputs: the number of outputs O.
        params: forgetting factor and initial scale (:class:`RLSParams`).

    ``update`` and ``predict`` take a state of shape (N,) in any float dtype; the weights and P
    are float64. Nothing is allocated per call apart from the returned value.
    """

    def __init__(self, n_features: int, n_outputs: int = 1, *, params: RLSParams = RLSParams()) -> None:
        if not isinstance(n_features, int) or n_features < 1:
            raise ValueError(f"n_features must be a positive integer, got {n_features!r}")
        if not isinstance(n_outputs, int) or n_outputs < 1:
            raise ValueError(f"n_outputs must be a positive integer, got {n_outputs!r}")
        self.params = params
        self.n_features = n_features
        self.n_outputs = n_outputs
        size = n_features + 1
        self._P = _packed_identity(size) * float(params.initial_scale)  # upper triangle, by rows
        self._w = np.zeros((n_outputs, size))
        self._z = np.ones(size)
        self._pending = np.zeros(size)  # P's rank-one update not yet applied (_rls_step)
        self._book = np.array([1.0, size * float(params.initial_scale), size * float(params.initial_scale)])
        self._gain = np.empty(size)
        self._target = np.empty(n_outputs)
        self._prior = np.empty(n_outputs)
        self.steps = 0

    # ------------------------------------------------------------------ learning
    def update(self, state: np.ndarray, target: float | np.ndarray) -> float | np.ndarray:
        """One RLS step toward ``target`` (a float, or shape (O,)); return the prior output.

        The prior output is w z before the update: what the readout answered on ``state`` before
        it saw ``target`` (a Python float if O = 1 and ``target`` is a scalar, else a new (O,)
        array).
        """
        self._load(state)
        target_array = np.asarray(target, dtype=np.float64)
        if target_array.size != self.n_outputs:
            raise ValueError(f"target must have {self.n_outputs} value(s), got shape {target_array.shape}")
        self._target[:] = target_array.reshape(-1)
        if not np.all(np.isfinite(self._target)):
            raise ValueError("target must be finite")
        _rls_step(self._P, self._w, self._z, self._target, float(self.params.forgetting), self._pending,
                  self._book, self._gain, self._prior)
        self.steps += 1
        if self.n_outputs == 1 and target_array.ndim == 0:
            return float(self._prior[0])
        return self._prior.copy()

    def update_many(self, states: np.ndarray, targets: np.ndarray) -> np.ndarray:
        """``update`` for every row of ``states`` (T, N) and ``targets`` (T,) or (T, O), in one
        compiled loop; returns the prior outputs, shaped like ``targets``."""
        states = np.asarray(states)
        if states.ndim != 2 or states.shape[1] != self.n_features:
            raise ValueError(f"states must have shape (T, {self.n_features}), got {states.shape}")
        targets = np.asarray(targets, dtype=np.float64)
        flat = targets.reshape(states.shape[0], -1) if targets.shape[:1] == states.shape[:1] else None
        if flat is None or flat.shape[1] != self.n_outputs or targets.ndim not in (1, 2):
            raise ValueError(f"targets must have shape ({states.shape[0]},) or ({states.shape[0]}, "
                             f"{self.n_outputs}), got {targets.shape}")
        if not (np.all(np.isfinite(states)) and np.all(np.isfinite(flat))):
            raise ValueError("states and targets must be finite")
        priors = np.empty_like(flat)
        _rls_many(self._P, self._w, np.ascontiguousarray(states, dtype=np.float64), np.ascontiguousarray(flat),
                  float(self.params.forgetting), self._pending, self._book, self._z, self._gain, priors)
        self.steps += states.shape[0]
        return priors.reshape(targets.shape)

    def predict(self, state: np.ndarray) -> float | np.ndarray:
        """W_out x + b_out for one state (N,): a Python float if O = 1, else a new (O,) array."""
        self._load(state)
        y = self._w @ self._z
        return float(y[0]) if self.n_outputs == 1 else y

    # ------------------------------------------------------------------ reading it out
    @property
    def W_out(self) -> np.ndarray:
        """The readout weights (O, N), a copy."""
        return self._w[:, :-1].copy()

    @property
    def b_out(self) -> np.ndarray:
        """The readout bias (O,), a copy."""
        return self._w[:, -1].copy()

    @property
    def inverse_correlation(self) -> np.ndarray:
        """P, the (N+1) x (N+1) inverse correlation matrix (a copy; the bias is the last row)."""
        _apply_pending(self._P, self._pending, self._book)
        return _unpacked(self._P, self.n_features + 1)

    def is_positive_definite(self) -> bool:
        """Whether P is (numerically) positive definite: its Cholesky factorisation succeeds."""
        _apply_pending(self._P, self._pending, self._book)
        try:
            np.linalg.cholesky(_unpacked(self._P, self.n_features + 1))
        except np.linalg.LinAlgError:
            return False
        return True

    def _load(self, state: np.ndarray) -> None:
        state = np.asarray(state)
        if state.shape != (self.n_features,):
            raise ValueError(f"state must have shape ({self.n_features},), got {state.shape}")
        self._z[:-1] = state
        if not math.isfinite(float(self._z[:-1].sum())):
            raise ValueError("state must be finite")


def _packed_identity(n: int) -> np.ndarray:
    """The n x n identity as its upper triangle, row after row."""
    packed = np.zeros(n * (n + 1) // 2)
    packed[np.concatenate([[0], np.cumsum(np.arange(n, 1, -1))])] = 1.0
    return packed


def _unpacked(packed: np.ndarray, n: int) -> np.ndarray:
    """The full symmetric n x n matrix of an upper triangle stored row after row."""
    full = np.zeros((n, n))
    full[np.triu_indices(n)] = packed
    lower = np.tril_indices(n, -1)
    full[lower] = full.T[lower]
    return full


@njit(cache=True, nogil=True, fastmath={"contract", "reassoc", "nsz", "arcp"})
def _rls_step(P, w, z, target, lam, pending, book, g, prior):
    """One RLS update of w (O, n) by z (n,) toward target (O,); prior (O,) <- w z before it.

    ``P`` is the upper triangle of the n x n matrix, row after row. ``book`` is [shrink, trace
    of the true P, trace bound]. P's rank-one update is applied lazily: the true matrix is
    (P - p pᵀ) * shrink with p = ``pending``. This call first applies it while computing P z in
    the same pass over the triangle (row i gives its own entry of P z and adds to the later
    ones), then leaves its own update pending. ``g`` is scratch.
    """
    n = z.shape[0]
    scale = book[0]
    for i in range(n):
        g[i] = 0.0
    start = 0
    for i in range(n):
        p_i = pending[i]
        z_i = z[i]
        length = n - i
        row = P[start:start + length]
        later_p = pending[i:]
        later_z = z[i:]
        later_g = g[i:]
        value = (row[0] - p_i * later_p[0]) * scale
        row[0] = value
        own = value * z_i
        for j in range(1, length):
            value = (row[j] - p_i * later_p[j]) * scale
            row[j] = value
            own += value * later_z[j]
            later_g[j] += value * z_i
        g[i] += own
        start += length
    denominator = lam
    for i in range(n):
        denominator += z[i] * g[i]
    for o in range(w.shape[0]):
        s = 0.0
        for i in range(n):
            s += w[o, i] * z[i]
        prior[o] = s
        step = (target[o] - s) / denominator
        for i in range(n):
            w[o, i] += step * g[i]
    root = 1.0 / math.sqrt(denominator)
    removed = 0.0
    for i in range(n):
        pending[i] = g[i] * root
        removed += pending[i] * pending[i]
    trace = book[1] - removed
    book[0] = 1.0 / lam if trace <= lam * book[2] else max(1.0, book[2] / trace)
    book[1] = trace * book[0]


@njit(cache=True, nogil=True)
def _rls_many(P, w, states, targets, lam, pending, book, z, g, priors):
    """``_rls_step`` for every row: z = [states[t]; 1] toward targets[t]; priors[t] <- w z."""
    n = states.shape[1]
    for t in range(states.shape[0]):
        for i in range(n):
            z[i] = states[t, i]
        z[n] = 1.0
        _rls_step(P, w, z, targets[t], lam, pending, book, g, priors[t])


@njit(cache=True, nogil=True)
def _apply_pending(P, pending, book):
    """Make the packed P the true matrix: P <- (P - p pᵀ) * shrink; then nothing is pending (and
    the tracked trace is recomputed)."""
    n = pending.shape[0]
    scale = book[0]
    trace = 0.0
    start = 0
    for i in range(n):
        p_i = pending[i]
        for j in range(i, n):
            P[start + j - i] = (P[start + j - i] - p_i * pending[j]) * scale
        trace += P[start]
        start += n - i
    for i in range(n):
        pending[i] = 0.0
    book[0] = 1.0
    book[1] = trace
