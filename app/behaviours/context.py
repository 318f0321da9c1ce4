"""The context input that tells one reservoir which behaviour to produce.

A model of K behaviours takes 34 + K inputs: the 17 distances, the 17 colours, then one column
per behaviour, ``scale`` in the column of the behaviour wanted and 0 in the others (one-hot).
To the reservoir library these are just extra input columns; what they mean is kept in the
model's annotations (``ESN.annotations``)::

    {"behaviours": ["explore", "follow-left:80"], "context_scale": 1.0}
"""

from __future__ import annotations

import math
from typing import Sequence

import numpy as np

from app.behaviours import parse_behaviour

SENSOR_INPUTS = 34
#: The context channel's value for the behaviour wanted. Fitted on explore + follow-left:60 in E1
#: (input scaling 5, as the lab and ``recna reproduce`` fit), the wall follower held its wall 17 %
#: of the steps at 0.5, 38 % at 1, 52 % at 2, 59-62 % at 3 and 53-56 % at 5 (alone: 55 %), and the
#: explorer's coverage stayed at 0.48-0.53 (docs/behaviours.md).
DEFAULT_CONTEXT_SCALE = 3.0


class ContextError(ValueError):
    """A model's behaviours or a behaviour asked of it do not fit together (one line)."""


def check_scale(scale: float) -> float:
    """Raise ValueError unless ``scale`` is a finite number > 0; return it as a float."""
    if not (isinstance(scale, (int, float)) and not isinstance(scale, bool) and math.isfinite(scale) and scale > 0):
        raise ValueError(f"the context scale must be a finite number > 0, got {scale!r}")
    return float(scale)


def context_vector(behaviours: Sequence[str], name: str, scale: float = DEFAULT_CONTEXT_SCALE) -> np.ndarray:
    """The K context inputs (float32) that select behaviour ``name`` among ``behaviours``."""
    canonical = parse_behaviour(name).name
    if canonical not in behaviours:
        raise ContextError(f"behaviour {canonical} is not one of this model's: {', '.join(behaviours)}")
    vector = np.zeros(len(behaviours), dtype=np.float32)
    vector[list(behaviours).index(canonical)] = check_scale(scale)
    return vector


def with_context(inputs: np.ndarray, context: np.ndarray) -> np.ndarray:
    """``inputs`` (T, 34) with the context vector appended to every row: (T, 34 + K) float32."""
    inputs = np.asarray(inputs, dtype=np.float32)
    out = np.empty((inputs.shape[0], inputs.shape[1] + context.shape[0]), dtype=np.float32)
    out[:, :inputs.shape[1]] = inputs
    out[:, inputs.shape[1]:] = context
    return out


def annotate(esn, behaviours: Sequence[str], scale: float) -> None:
    """Record in ``esn.annotations`` which behaviour each context column selects."""
    esn.annotations = {**esn.annotations, "behaviours": list(behaviours), "context_scale": check_scale(scale)}


def model_behaviours(esn, where: str = "the model") -> tuple[list[str], float]:
    """(behaviour names in column order, context scale) of a model; ``([], 1.0)`` for a model
    without context. Raises ContextError when its annotations and inputs disagree."""
    names = esn.annotations.get("behaviours")
    if names is None:
        if esn.input_dim != SENSOR_INPUTS:
            raise ContextError(f"{where}: a RECNA model needs {SENSOR_INPUTS} inputs (17 distances, 17 colours) "
                               f"or names the behaviours of its extra inputs; this one has {esn.input_dim} and no "
                               f"behaviours")
        return [], DEFAULT_CONTEXT_SCALE
    if not isinstance(names, list) or not names or not all(isinstance(n, str) for n in names):
        raise ContextError(f"{where}: annotations 'behaviours' must be a non-empty list of names")
    try:
        canonical = [parse_behaviour(n).name for n in names]
        scale = check_scale(esn.annotations.get("context_scale", DEFAULT_CONTEXT_SCALE))
    except ValueError as exc:
        raise ContextError(f"{where}: {exc}") from None
    if len(set(canonical)) != len(canonical):
        raise ContextError(f"{where}: behaviours repeat ({', '.join(canonical)})")
    if esn.input_dim != SENSOR_INPUTS + len(canonical):
        raise ContextError(f"{where}: {len(canonical)} behaviours need {SENSOR_INPUTS + len(canonical)} inputs, "
                           f"the reservoir has {esn.input_dim}")
    return canonical, scale


def behaviours_to_fit(named: Sequence[tuple[str, str | None]], order: Sequence[str] | None = None) -> list[str]:
    """The behaviours, in column order, of a readout fitted on demonstrations ``named`` as
    (file, behaviour or None) pairs.

    With ``order`` (canonical names) every demonstration must name one of them and each must be
    demonstrated. Without, the distinct behaviours in the order they first appear; one behaviour
    (or none) needs no context and gives ``[]``, a model as without behaviours. Raises
    ContextError naming the file that does not fit.
    """
    if order is not None:
        for path, behaviour in named:
            if behaviour not in order:
                raise ContextError(f"{path}: demonstrates {behaviour or 'no named behaviour'}, not one of "
                                   f"{', '.join(order)}")
        missing = [b for b in order if b not in {behaviour for _, behaviour in named}]
        if missing:
            raise ContextError(f"no demonstration of {', '.join(missing)}")
        return list(order)
    distinct: list[str] = []
    for _, behaviour in named:
        if behaviour is not None and behaviour not in distinct:
            distinct.append(behaviour)
    if len(distinct) < 2:
        return []
    for path, behaviour in named:
        if behaviour is None:
            raise ContextError(f"{path}: names no behaviour, the others demonstrate {', '.join(distinct)} "
                               f"(record it with recna record --behaviour NAME)")
    return distinct
