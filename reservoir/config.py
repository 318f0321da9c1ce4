"""The configuration of an echo state network: a frozen dataclass with the paper's defaults.

The presets are Table 2 of the RECNA paper: RECNA1 (400 units, one pool with leak rate 1),
RECNA2 (400 units, two halves with leak rates 0.1 and 1) and RECNA3 (600 units, same pools);
and one control, FEATURES-ONLY (RECNA1 with W = 0: nonlinear features, no memory).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Any, Iterable

FORMS = ("paper", "common")
#: Where ``spectral_radius`` is set: on W itself, or on the leaky update's Jacobian at the origin.
RADIUS_OF = ("W", "jacobian")
DTYPES = ("float32", "float64")

Pools = tuple[tuple[float, float], ...]


@dataclass(frozen=True, kw_only=True)
class ESNConfig:
    """Everything that determines a reservoir, apart from the random seed.

    Parameters
    ----------
    input_dim : int
        Number of inputs D (the RECNA controller has 34: 17 distance and 17 colour sensors).
    size : int
        Number of reservoir units N.
    pools : tuple of (fraction, leak rate) pairs
        Units are assigned to pools in order; fractions sum to 1 and the pool sizes are
        rounded so that they add up to ``size``. Leak rates lie in (0, 1].
    spectral_radius : float
        The recurrent matrix W (entries drawn from N(0, 1), dense) is rescaled so that its
        largest absolute eigenvalue is exactly this value (paper: 0.9). 0 is accepted in one
        case only, the ``FEATURES-ONLY`` control: every leak rate 1, so W = 0 and
        x(t) = tanh(W_in u(t) + b), the same random nonlinear features of the current input and
        no memory at all. With a leak rate below 1 a zero W would still keep a memory (the leak),
        so that combination is refused.
    radius_of : {"W", "jacobian"}
        "W" (the default, this reading of the paper): rho(W) = ``spectral_radius``. "jacobian":
        W is scaled instead so that the leaky update's Jacobian at the origin,
        J = diag(1 - a) + diag(a) W (both forms), has rho(J) = ``spectral_radius``
        (``reservoir.init.jacobian_scaled``). With every leak 1, J = W: the same network, bit for bit. A pool of
        leak a contributes 1 - a to J's diagonal, so a radius below max(1 - a) is unreachable and
        refused, and a radius equal to it gives W = 0.
    input_weight : float
        Nonzero input weights are +input_weight or -input_weight (paper: 0.2).
    input_density : float
        Probability that an input weight is nonzero, split evenly between the two signs
        (paper: 0.2, i.e. -0.2, +0.2, 0 with probabilities 0.1, 0.1, 0.8).
    input_scaling : float
        Multiplies W_in (default 1.0: the paper's values).
    bias_scaling : float
        The bias b is drawn uniformly from [-bias_scaling, bias_scaling]; the paper gives no
        value, so the default is 0 (no bias inside the reservoir).
    form : {"paper", "common"}
        "paper" (eq. 3): x(t) = tanh((1 - a) x(t-1) + a (W x(t-1) + W_in u(t) + b));
        "common": x(t) = (1 - a) x(t-1) + a tanh(W x(t-1) + W_in u(t) + b).
    dtype : {"float32", "float64"}
        Floating-point type of the simulation (states, step); readout training is float64.
    """

    input_dim: int
    size: int = 400
    pools: Pools = ((1.0, 1.0),)
    spectral_radius: float = 0.9
    input_weight: float = 0.2
    input_density: float = 0.2
    input_scaling: float = 1.0
    bias_scaling: float = 0.0
    form: str = "paper"
    dtype: str = "float32"
    radius_of: str = "W"

    def __post_init__(self) -> None:
        object.__setattr__(self, "pools", normalise_pools(self.pools))
        if not isinstance(self.input_dim, int) or isinstance(self.input_dim, bool) or self.input_dim < 1:
            raise ValueError(f"input_dim must be a positive integer, got {self.input_dim!r}")
        if not isinstance(self.size, int) or isinstance(self.size, bool) or self.size < 1:
            raise ValueError(f"size must be a positive integer, got {self.size!r}")
        if len(self.pools) > self.size:
            raise ValueError(f"{len(self.pools)} pools do not fit in {self.size} units")
        for name in ("spectral_radius", "input_weight", "input_scaling", "bias_scaling"):
            value = getattr(self, name)
            if not _is_real(value) or value < 0:
                raise ValueError(f"{name} must be a finite number >= 0, got {value!r}")
        if self.spectral_radius == 0 and any(leak != 1 for _, leak in self.pools):
            raise ValueError("spectral_radius 0 (no recurrence) needs every leak rate 1 (the FEATURES-ONLY "
                             f"control, no memory at all); pools {format_pools(self.pools)} would keep a memory")
        if not _is_real(self.spectral_radius) or self.spectral_radius < 0:
            raise ValueError(f"spectral_radius must be >= 0 (0 only for FEATURES-ONLY), got {self.spectral_radius!r}")
        if not _is_real(self.input_density) or not 0 <= self.input_density <= 1:
            raise ValueError(f"input_density must be in [0, 1], got {self.input_density!r}")
        if self.radius_of not in RADIUS_OF:
            raise ValueError(f"radius_of must be one of {', '.join(RADIUS_OF)}, got {self.radius_of!r}")
        floor = max(1 - leak for _, leak in self.pools)
        if self.radius_of == "jacobian" and self.spectral_radius < floor:
            raise ValueError(f"spectral_radius {self.spectral_radius:g} on the Jacobian is below its leak floor "
                             f"max(1 - a) = {floor:g} (pools {format_pools(self.pools)})")
        if self.form not in FORMS:
            raise ValueError(f"form must be one of {', '.join(FORMS)}, got {self.form!r}")
        if self.dtype not in DTYPES:
            raise ValueError(f"dtype must be one of {', '.join(DTYPES)}, got {self.dtype!r}")

    @classmethod
    def preset(cls, name: str, *, input_dim: int, **overrides: Any) -> "ESNConfig":
        """The configuration of a Table 2 model ("RECNA1", "RECNA2", "RECNA3"), with overrides."""
        key = name.upper()
        if key not in PRESETS:
            raise ValueError(f"unknown preset {name!r}; choose one of {', '.join(PRESETS)}")
        return cls(input_dim=input_dim, **{**PRESETS[key], **overrides})

    def replace(self, **changes: Any) -> "ESNConfig":
        """A copy with some fields changed (``dataclasses.replace``)."""
        return dataclasses.replace(self, **changes)

    def to_dict(self) -> dict[str, Any]:
        """Plain JSON-compatible fields (pools as lists of pairs)."""
        fields = dataclasses.asdict(self)
        fields["pools"] = [list(pair) for pair in self.pools]
        return fields


PRESETS: dict[str, dict[str, Any]] = {
    "RECNA1": {"size": 400, "pools": ((1.0, 1.0),)},
    "RECNA2": {"size": 400, "pools": ((0.5, 0.1), (0.5, 1.0))},
    "RECNA3": {"size": 600, "pools": ((0.5, 0.1), (0.5, 1.0))},
    # the memory control: RECNA1's 400 units, W_in and tanh with W = 0 and leak 1, so the state is
    # a fixed nonlinear function of the current input (the W draw is made and scaled to 0: W_in,
    # b and the state noise are network k's of RECNA1, drawn from their own generators)
    "FEATURES-ONLY": {"size": 400, "pools": ((1.0, 1.0),), "spectral_radius": 0.0},
}


def normalise_pools(pools: Iterable[Iterable[float]]) -> Pools:
    """Validate (fraction, leak) pairs and return them as a tuple of float pairs."""
    try:
        pairs = tuple((float(fraction), float(leak)) for fraction, leak in pools)
    except (TypeError, ValueError):
        raise ValueError(f"pools must be (fraction, leak rate) pairs, got {pools!r}") from None
    if not pairs:
        raise ValueError("pools must contain at least one (fraction, leak rate) pair")
    for fraction, leak in pairs:
        if not (math.isfinite(fraction) and fraction > 0):
            raise ValueError(f"pool fraction must be > 0, got {fraction}")
        if not (math.isfinite(leak) and 0 < leak <= 1):
            raise ValueError(f"pool leak rate must be in (0, 1], got {leak}")
    total = sum(fraction for fraction, _ in pairs)
    if abs(total - 1.0) > 1e-6:
        raise ValueError(f"pool fractions must sum to 1, got {total:g}")
    return pairs


def parse_pools(text: str) -> Pools:
    """Parse ``"0.5:0.1,0.5:1"`` into ((0.5, 0.1), (0.5, 1.0))."""
    pairs = []
    for item in text.split(","):
        parts = item.strip().split(":")
        if len(parts) != 2:
            raise ValueError(f"pools must look like '0.5:0.1,0.5:1' (fraction:leak,...), got {text!r}")
        try:
            pairs.append((float(parts[0]), float(parts[1])))
        except ValueError:
            raise ValueError(f"pools must look like '0.5:0.1,0.5:1' (fraction:leak,...), got {text!r}") from None
    return normalise_pools(pairs)


def format_pools(pools: Pools) -> str:
    """The inverse of :func:`parse_pools`: ``"0.5:0.1,0.5:1"``."""
    return ",".join(f"{fraction:g}:{leak:g}" for fraction, leak in pools)


def _is_real(value: Any) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)
