"""A study plan's overrides of the robot's and the reservoir's parameters, as trial arguments.

``recna study sensitivity`` changes one unstated choice at a time through an ablation plan's
``robot`` and ``reservoir`` pairs (``app.experiments.ablation.AblationPlan``). They enter a trial's
arguments, and so its cache key, only when given: the default plan's jobs keep their keys.
"""

from __future__ import annotations

from typing import Any


def robot_kwargs(plan: Any) -> dict[str, Any]:
    """``{"robot": overrides}`` for a trial of a plan with robot overrides, else {} (the default
    plan's job keys as they were)."""
    return {"robot": dict(plan.robot)} if plan.robot else {}


def reservoir_fields(config: str, overrides: tuple[tuple[str, Any], ...]) -> dict[str, Any]:
    """The plan's reservoir overrides that change ``config``'s networks: the FEATURES-ONLY control
    keeps its W = 0 (only a bias applies), and where every leak is 1 the leaky Jacobian is W, so
    ``radius_of`` is left out (the same network, and so the same jobs, as the default's)."""
    from reservoir.config import PRESETS

    leaks_one = all(leak == 1 for _, leak in PRESETS[config]["pools"])
    return {k: x for k, x in overrides if (config != "FEATURES-ONLY" or k == "bias_scaling")
            and not (k == "radius_of" and leaks_one)}
