"""The capacity verdicts of ``recna study behaviours``, from :mod:`app.experiments.verdicts`.

A row is one closed-loop test: ``seed``, ``size``, ``readout`` (``shared``, ``separate``,
``solo`` or ``supervisor``), ``k``, ``behaviour``, ``setting`` (``trained``: its own world,
``unseen``: a world it was not trained in) and ``task`` (higher is better).

For a size, a setting and k behaviours in one readout, behaviour i <= k is **kept** when the 95 %
bootstrap interval over root seeds of mean(shared_k) / mean(solo) (paired: the same root seed is
the same reservoir, demonstration and test stream) lies above ``ratio`` (``against_reference``;
where solo's interval touches 0 it is judged on the difference shared - ratio x solo); **lost**
when it lies below; else unresolved. The size **holds k** when every one of the first k is kept,
**fails k** when one is lost, and k is **unresolved** otherwise (``verdicts.all_of``).

The floor: each behaviour's solo task measure against its supervisor's on the same test streams,
the same test (``solo / supervisor`` above ``ratio``), so a poor solo student cannot hide behind
"relative to solo".
"""

from __future__ import annotations

from typing import Any, Sequence

from app.experiments.verdicts import against_reference, all_of, resampler

#: verdicts.py's verdict -> the capacity's word for k behaviours.
WORDS = {"held": "holds", "not held": "fails", "unresolved": "unresolved"}


def _tasks(rows: Sequence[dict], size: int | None, setting: str) -> dict[tuple, float]:
    return {(r["readout"], r["k"], r["behaviour"], r["seed"]): float(r["task"]) for r in rows
            if r["setting"] == setting and (r["size"] == size or r["readout"] == "supervisor")}


def kept(a: Sequence[float], b: Sequence[float], seeds: Sequence[int], ratio: float, *, what: str, of: str,
         metric: str) -> dict[str, Any]:
    """``a`` (one value per root seed of ``seeds``) against ``ratio`` x ``b``, paired by seed."""
    return against_reference(a, b, ratio, "above", what=what, of=of, rng=resampler(seeds, metric, 2),
                             units="root seeds")


def capacity_curve(rows: Sequence[dict], names: Sequence[str], size: int, setting: str,
                   ratio: float) -> list[dict[str, Any]]:
    """Per k = 1..len(names) with every test present: the verdict on the first k behaviours
    (module docstring) and each behaviour's entry (its ``value`` the ratio of the means)."""
    task = _tasks(rows, size, setting)
    seeds = sorted({s for (readout, _, name, s) in task if readout == "solo" and name == names[0]})
    curve = []
    for k in range(1, len(names) + 1):
        needed = [(kind, k if kind == "shared" else 1, n, s) for n in names[:k] for s in seeds
                  for kind in ("shared", "solo")]
        if not seeds or any(key not in task for key in needed):
            continue
        parts = []
        for name in names[:k]:
            shared = [task["shared", k, name, s] for s in seeds]
            solo = [task["solo", 1, name, s] for s in seeds]
            entry = kept(shared, solo, seeds, ratio, what=f"{name} sharing {k}", of=f"{name} solo",
                         metric=f"behaviours {size} {setting} {k} {name}")
            parts.append({"behaviour": name, **entry})
        verdict = all_of(parts, tested=f"each of the first {k} behaviours / solo", units="root seeds")
        curve.append({"size": size, "setting": setting, "k": k, "seeds": seeds,
                      "verdict": WORDS[verdict["verdict"]], "parts": parts})
    return curve


def holds_up_to(curve: Sequence[dict]) -> dict[str, Any]:
    """The largest k such that every k' <= k holds (0 if k = 1 does not), the first k that
    fails (None if none does) and the k left unresolved."""
    held = 0
    for point in sorted(curve, key=lambda p: p["k"]):
        if point["verdict"] != "holds" or point["k"] != held + 1:
            break
        held = point["k"]
    fails = [p["k"] for p in curve if p["verdict"] == "fails"]
    return {"holds": held, "first_fail": min(fails) if fails else None,
            "unresolved": [p["k"] for p in curve if p["verdict"] == "unresolved"],
            "tested": max((p["k"] for p in curve), default=0)}


def floor(rows: Sequence[dict], names: Sequence[str], size: int, setting: str, ratio: float) -> list[dict[str, Any]]:
    """Per behaviour: the solo student's task measure against its supervisor's on the same test
    streams (the same root seeds), and the supervisor's mean."""
    task = _tasks(rows, size, setting)
    out = []
    for name in names:
        seeds = sorted(s for (readout, _, n, s) in task if readout == "solo" and n == name
                       and ("supervisor", 1, n, s) in task)
        if not seeds:
            continue
        solo = [task["solo", 1, name, s] for s in seeds]
        boss = [task["supervisor", 1, name, s] for s in seeds]
        out.append({"behaviour": name, "size": size, "setting": setting, "seeds": seeds,
                    "supervisor_mean": sum(boss) / len(boss), "solo_mean": sum(solo) / len(solo),
                    **kept(solo, boss, seeds, ratio, what=f"{name} solo", of=f"{name} supervisor",
                           metric=f"behaviours floor {size} {setting} {name}")})
    return out


__all__ = ["WORDS", "capacity_curve", "floor", "holds_up_to", "kept"]
