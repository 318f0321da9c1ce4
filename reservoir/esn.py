"""The echo state network: state update (eq. 3), linear readout (eq. 4), ridge training.

State update, form "paper" (eq. 3 of the RECNA paper), with a the per-unit leak rates::

    x(t) = tanh((1 - a) * x(t-1) + a * (W x(t-1) + W_in u(t) + b) + nu(t))

form "common" (the leaky-integrator ESN of Jaeger et al. and reservoirpy)::

    x(t) = (1 - a) * x(t-1) + a * tanh(W x(t-1) + W_in u(t) + b + nu(t))

with x(0) = 0, and readout y(t) = W_out x(t) + b_out. There is no output feedback. The state
noise nu(t) ~ N(0, state_noise * I) is added to the argument of tanh, unscaled by a, and only
while :meth:`ESN.fit` harvests training states; :meth:`ESN.predict`, :meth:`ESN.run` and
:meth:`ESN.step` are noise-free.

For speed the "paper" form is computed as ``tanh(M x + (a*W_in) u + a*b)`` with
``M = diag(1 - a) + diag(a) W`` precomputed in the simulation dtype. In float32 the closed-loop
:meth:`ESN.step` is the compiled :func:`reservoir.kernels.esn_tick` that the compiled episode loop
also runs (fixed summation order, its own float32 tanh); the batch paths (:meth:`ESN.fit`,
:meth:`ESN.run`, :meth:`ESN.predict`) use numpy's BLAS, equal to it within float32 rounding.
"""

from __future__ import annotations

import hashlib
import math
from typing import Any, Callable, Sequence

import numpy as np

from reservoir.config import ESNConfig
from reservoir.init import Weights, component_sequences, make_weights, network_seed_sequence
from reservoir.kernels import esn_advance, esn_harvest, esn_tick, readout_rows
from reservoir.io import FORMAT_TAG, FORMAT_VERSION, ReservoirFileError, read_model, write_model
from reservoir.ridge import RidgeAccumulator

CHUNK_STEPS = 2048
DEFAULT_WASHOUT = 100
DEFAULT_RIDGE = 1e-6
DEFAULT_STATE_NOISE = 1e-6
#: The training record of a readout learned online (reservoir.online), kept by load.
ONLINE_TRAINING_KEYS = ("readout", "forgetting", "initial_scale", "online_nmse", "online_nmse_window")

Progress = Callable[[float], None]


class ESN:
    """An echo state network with leaky units, several leak-rate pools and a ridge readout.

    Parameters
    ----------
    config : ESNConfig, optional
        The configuration; if omitted, built from ``fields`` (``input_dim`` is then required).
        When both are given, ``fields`` override ``config``.
    seed : int or None
        Root seed. ``None`` draws fresh entropy (kept in :attr:`seed`, so the network can be
        made again).
    index : int
        Which network among those made from ``seed``: network k uses
        ``SeedSequence(seed).spawn(n)[k]``, split into children for W, W_in, b and the noise.
    **fields
        Any :class:`ESNConfig` field: ``input_dim``, ``size``, ``pools``, ``spectral_radius``,
        ``input_weight``, ``input_density``, ``input_scaling``, ``bias_scaling``, ``form``,
        ``dtype``.

    Notes
    -----
    :meth:`fit`, :meth:`predict` and :meth:`run` start from x = 0 and leave the closed-loop
    state used by :meth:`step` untouched.
    """

    def __init__(self, config: ESNConfig | None = None, *, seed: int | None = None, index: int = 0,
                 **fields: Any) -> None:
        if config is None:
            config = ESNConfig(**fields)
        elif fields:
            config = config.replace(**fields)
        sequence = network_seed_sequence(seed, index)
        weights = make_weights(config, component_sequences(sequence))
        self._setup(config, weights, seed=int(sequence.entropy), index=int(index))

    # ------------------------------------------------------------------ construction
    @classmethod
    def preset(cls, name: str, *, input_dim: int, seed: int | None = None, index: int = 0,
               **overrides: Any) -> "ESN":
        """A Table 2 network: "RECNA1" (400 units, leak 1), "RECNA2" (400, leaks 0.1 and 1),
        "RECNA3" (600, leaks 0.1 and 1); ``overrides`` change any other config field."""
        return cls(ESNConfig.preset(name, input_dim=input_dim, **overrides), seed=seed, index=index)

    @classmethod
    def _from_weights(cls, config: ESNConfig, weights: Weights, *, seed: int, index: int) -> "ESN":
        esn = cls.__new__(cls)
        esn._setup(config, weights, seed=seed, index=index)
        return esn

    def _setup(self, config: ESNConfig, weights: Weights, *, seed: int, index: int) -> None:
        self.config = config
        self.seed = seed
        self.index = index
        self.W, self.W_in, self.b, self.leak = weights.W, weights.W_in, weights.b, weights.leak
        self.W_out: np.ndarray | None = None
        self.b_out: np.ndarray | None = None
        self.training_nmse: float | None = None
        self.training: dict[str, Any] = {}
        #: JSON-compatible data of the application, saved and loaded with the model (e.g. what
        #: extra input columns mean); the library itself never reads it.
        self.annotations: dict[str, Any] = {}
        self._scalar_output = True
        dtype = np.dtype(config.dtype)
        n, d = self.size, self.input_dim
        a = self.leak[:, None]
        if config.form == "paper":
            recurrent = a * self.W
            recurrent[np.arange(n), np.arange(n)] += 1.0 - self.leak
            input_matrix, bias = a * self.W_in, self.leak * self.b
        else:
            recurrent, input_matrix, bias = self.W, self.W_in, self.b
        self._recurrent = np.ascontiguousarray(recurrent, dtype=dtype)  # M ("paper") or W
        self._input_matrix_t = np.ascontiguousarray(input_matrix.T, dtype=dtype)  # (D, N)
        self._bias = bias.astype(dtype)
        self._leak = self.leak.astype(dtype)
        self._one_minus_leak = (1.0 - self.leak).astype(dtype)
        # Closed loop: z = [x; u; 1] so one mat-vec gives the whole tanh argument.
        self._step_matrix = np.ascontiguousarray(np.hstack([recurrent, input_matrix, bias[:, None]]), dtype=dtype)
        self._step_matrix_t = np.ascontiguousarray(self._step_matrix.T)  # what esn_tick reads
        self._compiled_step = dtype == np.float32
        self._z = np.zeros(n + d + 1, dtype=dtype)
        self._z[-1] = 1.0
        self._x = self._z[:n]
        self._u = self._z[n:n + d]
        self._pre = np.zeros(n, dtype=dtype)
        self._paper_form = config.form == "paper"
        # (readout matrix over z, output buffer, the matrix's single row if the output is scalar,
        #  and for esn_tick that row's W_out part and b_out)
        self._readout: tuple[np.ndarray, np.ndarray, np.ndarray | None, np.ndarray, Any] | None = None

    # ------------------------------------------------------------------ properties
    @property
    def size(self) -> int:
        """Number of reservoir units N."""
        return self.config.size

    @property
    def input_dim(self) -> int:
        """Number of inputs D."""
        return self.config.input_dim

    @property
    def output_dim(self) -> int | None:
        """Number of readout outputs O (None before :meth:`fit`)."""
        return None if self.W_out is None else self.W_out.shape[0]

    @property
    def dtype(self) -> np.dtype:
        """Simulation dtype."""
        return self._z.dtype

    @property
    def state(self) -> np.ndarray:
        """A copy of the current closed-loop state x (shape (N,))."""
        return self._x.copy()

    @state.setter
    def state(self, value: np.ndarray) -> None:
        value = np.asarray(value)
        if value.shape != (self.size,):
            raise ValueError(f"state must have shape ({self.size},), got {value.shape}")
        if not np.all(np.isfinite(value)):
            raise ValueError("state must be finite")
        self._x[:] = value

    def __repr__(self) -> str:
        trained = "untrained" if self.W_out is None else f"trained, {self.output_dim} output(s)"
        return (f"ESN(size={self.size}, input_dim={self.input_dim}, pools={self.config.pools}, "
                f"spectral_radius={self.config.spectral_radius}, form={self.config.form!r}, "
                f"dtype={self.config.dtype!r}, seed={self.seed}, index={self.index}; {trained})")

    # ------------------------------------------------------------------ closed loop
    def reset(self) -> None:
        """Set the closed-loop state to x = 0."""
        self._x[:] = 0.0

    def step(self, u: np.ndarray) -> float | np.ndarray:
        """Advance the closed-loop state by one input u (shape (D,)) and return y = W_out x + b_out.

        Returns
        -------
        float or ndarray
            A Python float if the readout was fitted on 1-D targets (the RECNA turn angle);
            otherwise a preallocated array of shape (O,) that the next call overwrites (copy it
            to keep it). Nothing is allocated per call apart from that float (and the
            numpy scalar it is converted from).
        """
        readout = self._readout  # read once: fit() in another thread swaps the whole tuple
        if readout is None:
            raise RuntimeError("step() needs a trained readout: call fit() or load a model first")
        readout_matrix, y, scalar_row, w_out, b_out = readout
        if scalar_row is not None and self._compiled_step:
            self._set_input(u)
            return float(esn_tick(self._step_matrix_t, self._z, self._pre, self._paper_form, self._leak,
                                  self._one_minus_leak, w_out, b_out))
        self.advance(u)
        if scalar_row is not None:
            return float(scalar_row.dot(self._z))  # [W_out | 0 | b_out] · [x; u; 1]
        np.matmul(readout_matrix, self._z, out=y)
        return y

    def advance(self, u: np.ndarray) -> np.ndarray:
        """Advance the closed-loop state by one input u (shape (D,)), eq. (3); no readout needed.

        Returns the network's own state buffer x (shape (N,), simulation dtype): read it before
        the next call, never write to it (``state`` gives a copy). In float32 this is
        :func:`reservoir.kernels.esn_advance`, the state update of :meth:`step`.
        """
        self._set_input(u)
        if self._compiled_step:
            esn_advance(self._step_matrix_t, self._z, self._pre, self._paper_form, self._leak,
                        self._one_minus_leak)
            return self._x
        pre = self._pre
        np.matmul(self._step_matrix, self._z, out=pre)
        if self._paper_form:
            np.tanh(pre, out=self._x)
        else:
            np.tanh(pre, out=pre)
            pre *= self._leak
            self._x *= self._one_minus_leak
            self._x += pre
        return self._x

    def _set_input(self, u: np.ndarray) -> None:
        if getattr(u, "shape", None) != self._u.shape:
            u = np.asarray(u)
            if u.shape != self._u.shape:
                raise ValueError(f"u must have shape ({self.input_dim},), got {u.shape}")
        self._u[:] = u

    # ------------------------------------------------------------------ batch runs
    def run(self, U: np.ndarray, *, units: Sequence[int] | slice | None = None,
            chunk_steps: int = CHUNK_STEPS) -> np.ndarray:
        """States x(1..T) for inputs U (T, D) from x(0) = 0, without noise: shape (T, N).

        ``units`` selects columns (e.g. the 7 units a plot shows) to save memory.
        """
        U = self._check_inputs(U)
        columns = slice(None) if units is None else units
        width = np.arange(self.size)[columns].size
        states = np.empty((U.shape[0], width), dtype=self.dtype)
        for start, block in self._harvest(U, chunk_steps=chunk_steps):
            states[start:start + block.shape[0]] = block[:, columns]
        return states

    def predict(self, U: np.ndarray, *, chunk_steps: int = CHUNK_STEPS) -> np.ndarray:
        """Outputs y(1..T) for inputs U (T, D) from x(0) = 0, without noise.

        Returns shape (T,) if the readout was fitted on 1-D targets, else (T, O); simulation dtype.
        """
        if self._readout is None:
            raise RuntimeError("predict() needs a trained readout: call fit() or load a model first")
        U = self._check_inputs(U)
        readout_matrix, _, scalar_row, w_out, b_scalar = self._readout
        if scalar_row is not None and self._compiled_step:  # the outputs step() gives, bit for bit
            y = np.empty(U.shape[0], dtype=self.dtype)
            for start, block in self._harvest(U, chunk_steps=chunk_steps):
                readout_rows(w_out, block, b_scalar, y[start:start + block.shape[0]])
            return y
        W_out_t = np.ascontiguousarray(readout_matrix[:, :self.size].T)
        b_out = readout_matrix[:, -1]
        Y = np.empty((U.shape[0], readout_matrix.shape[0]), dtype=self.dtype)
        for start, block in self._harvest(U, chunk_steps=chunk_steps):
            out = Y[start:start + block.shape[0]]
            np.matmul(block, W_out_t, out=out)
            out += b_out
        return Y[:, 0] if scalar_row is not None else Y

    # ------------------------------------------------------------------ training
    def fit(self, inputs: np.ndarray | Sequence[tuple[np.ndarray, np.ndarray]],
            targets: np.ndarray | None = None, *, washout: int = DEFAULT_WASHOUT,
            ridge: float = DEFAULT_RIDGE, state_noise: float = DEFAULT_STATE_NOISE,
            progress: Progress | None = None, chunk_steps: int = CHUNK_STEPS) -> float:
        """Train the readout by ridge regression on harvested states; return the training NMSE.

        Parameters
        ----------
        inputs, targets : arrays (T, D) and (T,) or (T, O)
            One sequence. Alternatively pass a list of ``(U, Y)`` pairs as ``inputs`` (and no
            ``targets``): each sequence runs from x = 0 and drops its own washout.
        washout : int
            Initial steps of each sequence whose states are not used for training.
        ridge : float
            Per-sample ridge λ: minimises (1/n) Σ ||y_d - W_out x - b_out||² + λ ||W_out||²
            (b_out unregularised). The default 1e-6 equals the default state-noise variance, a
            regulariser of about the same strength, so it only guards the solve.
        state_noise : float
            Variance of the Gaussian noise added to the tanh argument while harvesting
            (paper: N(0, 1e-6)). 0 disables it. Drawn from the network's own noise generator,
            restarted at every fit, so fitting is reproducible.
        progress : callable, optional
            Called as ``progress(fraction)`` with fractions from 0 to 1 after every chunk of
            steps; an exception raised by it aborts the fit and leaves the network unchanged.

        Returns
        -------
        float
            Training NMSE (eq. 5, averaged over outputs) of the fitted readout on the harvested
            (noisy) states after washout, computed from the accumulated statistics; also stored
            as :attr:`training_nmse`, with the full record in :attr:`training`.
        """
        sequences, scalar_output = self._check_sequences(inputs, targets, washout)
        _check_ridge(ridge)
        noise_rng = np.random.default_rng(component_sequences(network_seed_sequence(self.seed, self.index))["noise"])
        digest = hashlib.sha256()
        accumulator = self._accumulate(sequences, washout=washout, state_noise=state_noise, noise_rng=noise_rng,
                                       progress=progress, chunk_steps=chunk_steps, digest=digest)
        self._solve(accumulator, ridge, scalar_output=scalar_output, record={
            "washout": int(washout), "state_noise": float(state_noise), "training_sequences": len(sequences),
            "training_data_sha256": digest.hexdigest()})
        if progress is not None:
            progress(1.0)
        return self.training_nmse

    def statistics(self, inputs: np.ndarray | Sequence[tuple[np.ndarray, np.ndarray]],
                   targets: np.ndarray | None = None, *, washout: int = DEFAULT_WASHOUT,
                   state_noise: float = DEFAULT_STATE_NOISE, noise_rng: np.random.Generator | None = None,
                   chunk_steps: int = CHUNK_STEPS) -> RidgeAccumulator:
        """The ridge statistics :meth:`fit` solves, for one sequence or a list of (U, Y) pairs.

        Harvests the states as :meth:`fit` does (each sequence from x = 0, its own washout, the
        state noise of variance ``state_noise`` drawn from ``noise_rng``; without one, from the
        network's own noise generator restarted, as in :meth:`fit`) and returns the
        :class:`RidgeAccumulator` of (state, target) pairs after washout; the readout is not
        changed. Accumulators of several calls add up (:meth:`RidgeAccumulator.merged`), so the
        readouts of many subsets of some sequences cost one harvest of each sequence;
        :meth:`fit_statistics` solves one.
        """
        sequences, _ = self._check_sequences(inputs, targets, washout)
        if noise_rng is None:
            noise_rng = np.random.default_rng(component_sequences(network_seed_sequence(self.seed, self.index))["noise"])
        return self._accumulate(sequences, washout=washout, state_noise=state_noise, noise_rng=noise_rng,
                                chunk_steps=chunk_steps)

    def fit_statistics(self, accumulator: RidgeAccumulator, *, ridge: float = DEFAULT_RIDGE,
                       scalar_output: bool = True) -> float:
        """Set the readout to the ridge solution of ``accumulator`` (from :meth:`statistics`);
        return its NMSE on the accumulated samples (also :attr:`training_nmse`).

        ``scalar_output`` (with one output column) makes :meth:`step` return a float, as 1-D
        targets do in :meth:`fit`.
        """
        if not isinstance(accumulator, RidgeAccumulator) or accumulator.n_features != self.size:
            raise ValueError(f"accumulator must be a RidgeAccumulator over {self.size} features")
        _check_ridge(ridge)
        self._solve(accumulator, ridge, scalar_output=scalar_output, record={})
        return self.training_nmse

    def _accumulate(self, sequences, *, washout: int, state_noise: float, noise_rng: np.random.Generator,
                    chunk_steps: int, progress: Progress | None = None, digest=None) -> RidgeAccumulator:
        if not (isinstance(state_noise, (int, float)) and math.isfinite(state_noise) and state_noise >= 0):
            raise ValueError(f"state_noise (a variance) must be a finite number >= 0, got {state_noise!r}")
        accumulator = RidgeAccumulator(self.size, sequences[0][1].shape[1])
        total_steps = sum(U.shape[0] for U, _ in sequences)
        done = 0
        if progress is not None:
            progress(0.0)
        for U, Y in sequences:
            if digest is not None:
                _update_digest(digest, U, Y)
            for start, block in self._harvest(U, chunk_steps=chunk_steps, noise_rng=noise_rng,
                                              noise_std=math.sqrt(state_noise)):
                stop = start + block.shape[0]
                skip = max(0, washout - start)
                if skip < block.shape[0]:
                    accumulator.add(block[skip:], Y[start + skip:stop])
                done += block.shape[0]
                if progress is not None:
                    progress(0.95 * done / total_steps)
        return accumulator

    def _solve(self, accumulator: RidgeAccumulator, ridge: float, *, scalar_output: bool, record: dict) -> None:
        W_out, b_out = accumulator.solve(float(ridge))
        per_output = accumulator.nmse(W_out, b_out)
        self._set_readout(W_out, b_out, scalar_output=scalar_output)
        self.training_nmse = float(np.mean(per_output))
        self.training = {**record, "ridge": float(ridge), "training_steps": int(accumulator.count),
                         "training_nmse": self.training_nmse, "training_nmse_per_output": per_output.tolist()}

    def set_readout(self, W_out: np.ndarray, b_out: np.ndarray, *, scalar_output: bool = True,
                    training: dict[str, Any] | None = None) -> None:
        """Install a readout trained elsewhere (e.g. online, :class:`reservoir.OnlineESN`).

        ``W_out`` (O, N) and ``b_out`` (O,) are copied as float64; ``scalar_output`` makes
        ``step`` return a float when O = 1; ``training`` (JSON-compatible) replaces the training
        record that :meth:`save` writes, its ``training_nmse`` (if any) becomes
        :attr:`training_nmse`. Raises ValueError for wrong shapes or non-finite values.
        """
        W_out = np.array(W_out, dtype=np.float64, ndmin=2)
        b_out = np.array(b_out, dtype=np.float64, ndmin=1)
        if W_out.shape[1:] != (self.size,) or b_out.shape != (W_out.shape[0],):
            raise ValueError(f"W_out must have shape (O, {self.size}) and b_out (O,), got {W_out.shape} and {b_out.shape}")
        if not (np.all(np.isfinite(W_out)) and np.all(np.isfinite(b_out))):
            raise ValueError("W_out and b_out must be finite")
        self._set_readout(W_out, b_out, scalar_output=scalar_output)
        self.training = dict(training or {})
        value = self.training.get("training_nmse")
        self.training_nmse = float(value) if isinstance(value, (int, float)) else None

    def _set_readout(self, W_out: np.ndarray, b_out: np.ndarray, *, scalar_output: bool) -> None:
        self.W_out = np.asarray(W_out, dtype=np.float64)
        self.b_out = np.asarray(b_out, dtype=np.float64)
        readout = np.zeros((self.W_out.shape[0], self._z.shape[0]))
        readout[:, :self.size] = self.W_out
        readout[:, -1] = self.b_out
        self._scalar_output = bool(scalar_output) and self.W_out.shape[0] == 1
        readout = readout.astype(self.dtype)
        self._readout = (readout, np.zeros(readout.shape[0], dtype=self.dtype),
                         readout[0].copy() if self._scalar_output else None,
                         np.ascontiguousarray(readout[0, :self.size]), readout[0, -1])

    # ------------------------------------------------------------------ the harvest loop
    def _harvest(self, U: np.ndarray, *, chunk_steps: int, noise_rng: np.random.Generator | None = None,
                 noise_std: float = 0.0):
        """Yield (start, states) blocks of at most ``chunk_steps`` rows, from x(0) = 0.

        Each block is a view into one reused buffer: consume it before the next iteration.
        In float32 the states are :func:`reservoir.kernels.esn_harvest`'s, the closed loop's sums
        (one compiled call a block); in float64 the input drive (a W_in) U + a b ("paper") or
        W_in U + b ("common") is one GEMM a block and the recurrence numpy's.
        """
        if chunk_steps < 1:
            raise ValueError(f"chunk_steps must be >= 1, got {chunk_steps}")
        dtype = self.dtype
        n = self.size
        block_rows = min(chunk_steps, max(U.shape[0], 1))
        states = np.empty((block_rows, n), dtype=dtype)
        carried = np.zeros(n, dtype=dtype)
        scratch = np.empty(n, dtype=dtype)
        paper = self.config.form == "paper"
        if self._compiled_step:  # the closed loop's kernel: the same states for the same inputs
            z = np.zeros(self._z.shape[0], dtype=dtype)
            z[-1] = 1.0
            no_noise = np.zeros((0, n), dtype=dtype)
            for start in range(0, U.shape[0], block_rows):
                rows = min(block_rows, U.shape[0] - start)
                noise = no_noise
                if noise_rng is not None and noise_std > 0:
                    noise = noise_rng.standard_normal((rows, n), dtype=dtype)
                    noise *= noise_std
                esn_harvest(self._step_matrix_t, z, scratch, paper, self._leak,
                            self._one_minus_leak, U[start:start + rows], noise, states[:rows])
                del noise
                yield start, states[:rows]
            return
        drive = np.empty((block_rows, n), dtype=dtype)
        recurrent, leak, one_minus_leak = self._recurrent, self._leak, self._one_minus_leak
        for start in range(0, U.shape[0], block_rows):
            rows = min(block_rows, U.shape[0] - start)
            X, D = states[:rows], drive[:rows]
            np.matmul(U[start:start + rows], self._input_matrix_t, out=D)
            D += self._bias
            if noise_rng is not None and noise_std > 0:
                noise = noise_rng.standard_normal((rows, n), dtype=dtype)
                noise *= noise_std
                D += noise
                del noise
            previous = carried
            if paper:
                for t in range(rows):
                    row = X[t]
                    np.matmul(recurrent, previous, out=row)
                    row += D[t]
                    np.tanh(row, out=row)
                    previous = row
            else:
                for t in range(rows):
                    row = X[t]
                    np.matmul(recurrent, previous, out=scratch)
                    scratch += D[t]
                    np.tanh(scratch, out=scratch)
                    scratch *= leak
                    np.multiply(previous, one_minus_leak, out=row)
                    row += scratch
                    previous = row
            carried[:] = X[rows - 1]
            yield start, X

    # ------------------------------------------------------------------ validation
    def _check_inputs(self, U: np.ndarray, what: str = "U") -> np.ndarray:
        U = np.asarray(U)
        if U.ndim != 2 or U.shape[1] != self.input_dim:
            raise ValueError(f"{what} must have shape (T, {self.input_dim}), got {U.shape}")
        if U.dtype.kind not in "fiub":
            raise ValueError(f"{what} must hold numbers, got dtype {U.dtype}")
        U = np.ascontiguousarray(U, dtype=self.dtype)
        if not _all_finite(U):
            raise ValueError(f"{what} contains NaN or infinite values")
        return U

    def _check_sequences(self, inputs, targets, washout) -> tuple[list[tuple[np.ndarray, np.ndarray]], bool]:
        if not isinstance(washout, (int, np.integer)) or isinstance(washout, bool) or washout < 0:
            raise ValueError(f"washout must be an integer >= 0, got {washout!r}")
        if targets is None:
            if isinstance(inputs, np.ndarray) or not isinstance(inputs, (list, tuple)) or not inputs:
                raise ValueError("fit() needs targets, or a non-empty list of (U, Y) pairs as inputs")
            pairs = list(inputs)
        else:
            pairs = [(inputs, targets)]
        sequences = []
        scalar_kinds = set()
        for k, pair in enumerate(pairs):
            label = "" if targets is not None else f" of sequence {k}"
            try:
                U, Y = pair
            except (TypeError, ValueError):
                raise ValueError(f"sequence {k} must be a (U, Y) pair") from None
            U = self._check_inputs(U, f"U{label}")
            Y = np.asarray(Y)
            if Y.dtype.kind not in "fiub" or Y.ndim not in (1, 2) or Y.shape[0] != U.shape[0]:
                raise ValueError(f"Y{label} must have shape ({U.shape[0]},) or ({U.shape[0]}, O) "
                                 f"to match U, got {Y.shape}")
            scalar_kinds.add(Y.ndim == 1)
            Y = Y.reshape(U.shape[0], -1)  # a view: converted to float64 a chunk at a time
            if Y.shape[1] < 1:
                raise ValueError(f"Y{label} has no output columns")
            if not _all_finite(Y):
                raise ValueError(f"Y{label} contains NaN or infinite values")
            if U.shape[0] <= washout:
                raise ValueError(f"sequence{label} has {U.shape[0]} steps, not more than the washout {washout}")
            sequences.append((U, Y))
        if len({Y.shape[1] for _, Y in sequences}) > 1 or len(scalar_kinds) > 1:
            raise ValueError("all sequences must have targets of the same shape (T,) or (T, O)")
        return sequences, scalar_kinds.pop()

    # ------------------------------------------------------------------ files
    def save(self, path) -> None:
        """Write the network and its readout to ``path`` (.npz, atomically); see reservoir.io."""
        if self.W_out is None:
            raise RuntimeError("save() needs a trained readout: call fit() first")
        meta = {"format": FORMAT_TAG, "version": FORMAT_VERSION, **self.config.to_dict(),
                "seed": self.seed, "index": self.index, "scalar_output": self._scalar_output, **self.training}
        if self.annotations:
            meta["annotations"] = self.annotations
        write_model(path, {"W": self.W, "W_in": self.W_in, "b": self.b, "leak": self.leak,
                           "W_out": self.W_out, "b_out": self.b_out}, meta)

    @classmethod
    def load(cls, path) -> "ESN":
        """Read a file written by :meth:`save`; raises ReservoirFileError for a bad file."""
        arrays, meta = read_model(path)
        fields = {key: meta[key] for key in ESNConfig.__dataclass_fields__ if key in meta}
        try:
            config = ESNConfig(**fields)
            seed, index = int(meta["seed"]), int(meta["index"])
        except (TypeError, ValueError) as exc:
            raise ReservoirFileError(path, f"bad configuration in meta ({exc})") from None
        if config.input_dim != arrays["W_in"].shape[1]:
            raise ReservoirFileError(path, f"meta input_dim {config.input_dim} does not match W_in")
        weights = Weights(W=arrays["W"], W_in=arrays["W_in"], b=arrays["b"], leak=arrays["leak"])
        esn = cls._from_weights(config, weights, seed=seed, index=index)
        esn._set_readout(arrays["W_out"], arrays["b_out"], scalar_output=bool(meta["scalar_output"]))
        esn.training = {key: meta[key] for key in ("washout", "ridge", "state_noise", "training_steps",
                                                   "training_sequences", "training_nmse",
                                                   "training_nmse_per_output", "training_data_sha256",
                                                   *ONLINE_TRAINING_KEYS)
                        if key in meta}
        annotations = meta.get("annotations", {})
        if not isinstance(annotations, dict):
            raise ReservoirFileError(path, "meta annotations must be a JSON object")
        esn.annotations = annotations
        nmse_value = esn.training.get("training_nmse")
        esn.training_nmse = float(nmse_value) if isinstance(nmse_value, (int, float)) else None
        return esn


def _check_ridge(ridge) -> None:
    if not (isinstance(ridge, (int, float)) and math.isfinite(ridge) and ridge >= 0):
        raise ValueError(f"ridge must be a finite number >= 0, got {ridge!r}")


def _update_digest(digest, U: np.ndarray, Y: np.ndarray, rows: int = 16384) -> None:
    """Add one sequence to the training-data checksum: the header "T,D,O;", then the bytes of U
    and of Y (T, O) as little-endian float64 in C order (fed a block of rows at a time)."""
    digest.update(f"{U.shape[0]},{U.shape[1]},{Y.shape[1]};".encode())
    for array in (U, Y):
        for start in range(0, array.shape[0], rows):
            digest.update(np.ascontiguousarray(array[start:start + rows], dtype="<f8").data)


def _all_finite(array: np.ndarray, rows: int = 16384) -> bool:
    """np.isfinite(array).all(), a block of rows at a time (no temporary as large as the array)."""
    if array.dtype.kind in "iub":
        return True
    return all(np.isfinite(array[start:start + rows]).all() for start in range(0, array.shape[0], rows))


def ensemble(config: ESNConfig, n: int, *, seed: int | None) -> list[ESN]:
    """``n`` different networks of one configuration: ``ESN(config, seed=seed, index=k)``, k < n."""
    if seed is None:
        seed = int(np.random.SeedSequence().entropy)
    return [ESN(config, seed=seed, index=k) for k in range(n)]
