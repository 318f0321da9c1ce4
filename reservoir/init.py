"""Random weights of a reservoir, each component from its own child generator.

One network is identified by ``(seed, index)``: its seed sequence is
``numpy.random.SeedSequence(seed).spawn(n)[index]`` (for any ``n > index``), and that
sequence is split once more into four children for W, W_in, b and the state noise.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from reservoir.config import ESNConfig, Pools

COMPONENTS = ("W", "W_in", "b", "noise")


@dataclass(frozen=True)
class Weights:
    """The fixed (untrained) part of an echo state network, in float64."""

    W: np.ndarray  # (N, N) recurrent weights
    W_in: np.ndarray  # (N, D) input weights
    b: np.ndarray  # (N,) bias
    leak: np.ndarray  # (N,) leak rate of every unit


def network_seed_sequence(seed: int | None, index: int = 0) -> np.random.SeedSequence:
    """The seed sequence of network ``index`` among the networks made from ``seed``.

    Equal to ``SeedSequence(seed).spawn(n)[index]``; ``seed=None`` draws fresh entropy.
    """
    if not isinstance(index, (int, np.integer)) or isinstance(index, bool) or index < 0:
        raise ValueError(f"index must be an integer >= 0, got {index!r}")
    root = np.random.SeedSequence(seed)
    return np.random.SeedSequence(root.entropy, spawn_key=(*root.spawn_key, int(index)))


def component_sequences(sequence: np.random.SeedSequence) -> dict[str, np.random.SeedSequence]:
    """One child seed sequence per component (W, W_in, b, noise), spawned from ``sequence``."""
    fresh = np.random.SeedSequence(sequence.entropy, spawn_key=sequence.spawn_key)
    return dict(zip(COMPONENTS, fresh.spawn(len(COMPONENTS))))


def pool_sizes(pools: Pools, size: int) -> list[int]:
    """Units per pool: boundaries at ``round(size * cumulative fraction)``, so sizes add up."""
    cumulative = np.cumsum([fraction for fraction, _ in pools])
    bounds = [0] + [int(round(size * c)) for c in cumulative[:-1]] + [size]
    return [hi - lo for lo, hi in zip(bounds[:-1], bounds[1:])]


def leak_rates(pools: Pools, size: int) -> np.ndarray:
    """The per-unit leak rate vector a: pool 0 takes the first units, pool 1 the next, ..."""
    sizes = pool_sizes(pools, size)
    return np.concatenate([np.full(n, leak) for n, (_, leak) in zip(sizes, pools)])


def recurrent_weights(rng: np.random.Generator, size: int, spectral_radius: float) -> np.ndarray:
    """Dense W with entries from N(0, 1), rescaled to the given spectral radius (max |eig|);
    all zeros for a radius of 0 (the FEATURES-ONLY control, ``reservoir.config``)."""
    W = rng.standard_normal((size, size))
    if spectral_radius == 0:
        return np.zeros_like(W)
    radius = float(np.max(np.abs(np.linalg.eigvals(W))))
    return W * (spectral_radius / radius)


def jacobian_scaled(W: np.ndarray, leak: np.ndarray, spectral_radius: float) -> np.ndarray:
    """``s W`` with s >= 0 such that the leaky update's Jacobian at the origin,
    J(s) = diag(1 - a) + s diag(a) W, has spectral radius ``spectral_radius`` (to 1e-12 relative).

    rho(J(0)) = max(1 - a) and rho(J(s)) grows with s (for a dense Gaussian W; checked, not
    assumed: the root is bracketed before it is solved, by ``scipy.optimize.brentq``). A radius
    equal to max(1 - a) gives W = 0 (s = 0); every leak 1 gives s = ``spectral_radius`` / rho(W)."""
    from scipy.optimize import brentq

    if not W.any():
        return W
    base = np.diag(1.0 - leak)
    scaled = leak[:, None] * W

    def excess(s: float) -> float:
        return float(np.max(np.abs(np.linalg.eigvals(base + s * scaled)))) - spectral_radius

    low = excess(0.0)
    if low > 1e-12:
        raise ValueError(f"spectral radius {spectral_radius:g} is below the Jacobian's leak floor {low + spectral_radius:g}")
    if low >= -1e-12:
        return np.zeros_like(W)
    high = spectral_radius / float(np.max(np.abs(np.linalg.eigvals(scaled))))
    while excess(high) < 0:
        high *= 2.0
    s = brentq(excess, 0.0, high, xtol=1e-14, rtol=1e-13)
    return s * W


def input_weights(rng: np.random.Generator, size: int, input_dim: int, *, weight: float,
                  density: float, scaling: float) -> np.ndarray:
    """W_in with entries -weight, +weight, 0 with probabilities density/2, density/2, 1-density."""
    draw = rng.random((size, input_dim))
    W_in = np.zeros((size, input_dim))
    W_in[draw < density / 2] = -weight
    W_in[(draw >= density / 2) & (draw < density)] = weight
    return W_in * scaling


def bias_vector(rng: np.random.Generator, size: int, scaling: float) -> np.ndarray:
    """b uniform in [-scaling, scaling] (zeros when scaling is 0, the default)."""
    return rng.uniform(-1.0, 1.0, size) * scaling


def make_weights(config: ESNConfig, sequences: dict[str, np.random.SeedSequence]) -> Weights:
    """Draw W, W_in and b for ``config``, each from its component's generator."""
    generators = {name: np.random.default_rng(sequences[name]) for name in ("W", "W_in", "b")}
    leak = leak_rates(config.pools, config.size)
    W = recurrent_weights(generators["W"], config.size, config.spectral_radius)
    if config.radius_of == "jacobian" and np.any(leak != 1):    # every leak 1: J = W, the same network
        W = jacobian_scaled(W, leak, config.spectral_radius)
    return Weights(
        W=W,
        W_in=input_weights(generators["W_in"], config.size, config.input_dim, weight=config.input_weight,
                           density=config.input_density, scaling=config.input_scaling),
        b=bias_vector(generators["b"], config.size, config.bias_scaling),
        leak=leak,
    )
