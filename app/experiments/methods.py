"""The paper's method and the lab's, and the lab's changes one by one.

The paper's method, as far as the paper states it: each network is fitted to the teacher's
recorded commands (no transformation of the targets), with input weights -0.2 / +0.2 / 0 at
probabilities 0.1 / 0.1 / 0.8 (input scaling 1), no exploration drift on the student, and a
teacher without rules added to make it easier to imitate (no fixed escape side after a capture:
the side comes from the threat's bearing, as conditioning gives it). Where the paper is silent
both methods use the same choices: a washout of 100 steps, a per-sample ridge of 1e-6, state
noise of variance 1e-6 during fitting (the paper's N(0, 1e-6)), and the teacher of
``docs/teacher.md`` (a reconstruction of INASY).

The lab's method is the paper's with the five :data:`CHANGES`.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Any

from app.experiments.plan import FULL, Plan


@dataclass(frozen=True)
class Change:
    """One of the lab's changes to the paper's method: the plan fields it sets each way."""

    name: str
    what: str
    paper: dict[str, Any]
    lab: dict[str, Any]


CHANGES: tuple[Change, ...] = (
    Change("labels", "noise-averaged labels: the teacher's mean command over 16 re-sensings of each pose "
           "(uses the simulator as an oracle)", {"label_samples": 0}, {"label_samples": FULL.label_samples}),
    Change("input-scaling", "input weights 5 x the paper's +-0.2", {"input_scaling": 1.0},
           {"input_scaling": FULL.input_scaling}),
    Change("hard-turns", "labels of at least 10 degrees fitted as +-35 (the controller clips to 15)",
           {"extend_saturated": 0.0}, {"extend_saturated": FULL.extend_saturated, "extend_from": FULL.extend_from}),
    Change("escape-side", "a teacher with a fixed escape side (left) after a capture",
           {"escape_side_after_capture": 0.0}, {"escape_side_after_capture": FULL.escape_side_after_capture}),
    Change("drift", "a 1-degree exploration drift on the student in E3 and E4", {"student_drift_deg": 0.0},
           {"student_drift_deg": FULL.student_drift_deg}),
)

METHODS = ("paper", "lab")

#: The plan fields the methods set; a CLI override of one of them is refused with ``--method both``.
METHOD_FIELDS = tuple(sorted({k for c in CHANGES for k in (*c.paper, *c.lab)}))


def change(name: str) -> Change:
    for c in CHANGES:
        if c.name == name:
            return c
    raise ValueError(f"unknown change {name!r}; known: {', '.join(c.name for c in CHANGES)}")


def with_changes(plan: Plan, names, method: str) -> Plan:
    """``plan`` under the paper's method with the changes ``names`` made: each named change's lab
    fields, every other change's paper fields; ``method`` names the result. Raises ValueError
    naming an unknown change."""
    on = {change(name).name for name in names}
    fields: dict[str, Any] = {}
    for c in CHANGES:
        fields.update(c.lab if c.name in on else c.paper)
    return replace(plan, **fields, method=method)


def method_plan(plan: Plan, method: str) -> Plan:
    """``plan`` under ``method``: "paper", "lab", "paper+CHANGE" (one change added to the paper's
    method) or "lab-CHANGE" (one removed from the lab's). Step and network counts and the root
    seed stay ``plan``'s."""
    every = [c.name for c in CHANGES]
    if method in METHODS:
        return with_changes(plan, every if method == "lab" else [], method)
    if method.startswith("paper+"):
        return with_changes(plan, [change(method.removeprefix("paper+")).name], method)
    if method.startswith("lab-"):
        removed = change(method.removeprefix("lab-")).name
        return with_changes(plan, [name for name in every if name != removed], method)
    raise ValueError(f"unknown method {method!r}: paper, lab, paper+CHANGE or lab-CHANGE")


def describe(plan: Plan) -> list[str]:
    """Which of the lab's changes ``plan`` has, one phrase each (empty: the paper's method)."""
    out = []
    for c in CHANGES:
        if all(getattr(plan, k) == v for k, v in c.lab.items()) and any(getattr(plan, k) != v for k, v in c.paper.items()):
            out.append(c.what)
    return out
