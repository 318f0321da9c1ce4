"""``ablation.md``: the variants' metrics with their intervals, and what each change buys."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from app.experiments.ablation_verdicts import ablation_verdicts
from recna_files.fileio import atomic_write_bytes

STUDENT = ("E1 collisions per 10k", "E2 collisions per 10k", "E3 captures per 100k", "E3 collisions per 100k",
           "E1 roughness (deg/step)", "E1 shadow teacher's roughness on the student's path (deg/step)", "E1 coverage",
           "E2 coverage", "NMSE in-sample (targets fitted)", "NMSE held out (second demo's commands)",
           "NMSE held out (second demo's targets of the kind fitted)")
TEACHER = ("E1 INASY collisions per 10k", "E2 INASY collisions per 10k", "E3 INASY captures per 100k",
           "E3 INASY collisions per 100k", "E1 INASY roughness (deg/step)")
TIMESCALES = ("E2 collisions per 10k", "E2 collisions per 10k, RECNA2", "E2 collisions per 10k, RECNA3",
              "timescales: E2 collisions RECNA1 - RECNA2", "timescales: E2 collisions RECNA2 - RECNA3",
              "timescales: E2 collisions RECNA1 - RECNA3", "timescales: NMSE held out RECNA1 - RECNA2",
              "timescales: NMSE held out RECNA2 - RECNA3", "timescales: NMSE in-sample RECNA1 - RECNA2",
              "timescales: NMSE in-sample RECNA2 - RECNA3")


def cell(stat: dict[str, Any] | None, digits: int = 2) -> str:
    """``mean [low, high]`` (no interval from one seed)."""
    if stat is None:
        return "-"
    text = f"{stat['mean']:.{digits}f}"
    if stat.get("low") is not None:
        text += f" [{stat['low']:.{digits}f}, {stat['high']:.{digits}f}]"
    return text


def _digits(name: str) -> int:
    return 3 if "NMSE" in name or "coverage" in name or "fraction" in name else 2 if "roughness" in name or "timescales" in name else 1


def _table(rows: list[dict], names: tuple[str, ...], source: str, first: str = "variant") -> list[str]:
    lines = [f"| {first} | seeds | " + " | ".join(names) + " |", "|---|---|" + "---|" * len(names)]
    for row in rows:
        stats = row.get(source) or {}
        lines.append(f"| {row['name']} | {row['seeds']} | " +
                     " | ".join(cell(stats.get(n), _digits(n)) for n in names) + " |")
    return lines


def _time(table: dict[str, Any], ledger: str = "runs/launches.json", of: str = "") -> str:
    """The wall time of every launch into the folder (``ledger``), this one's apart; ``of``: what
    the launches were, where the folder's ledger counts one kind ("of a factorial ")."""
    launches = table.get("launches") or [{"seconds": table["seconds"]}]
    if len(launches) == 1:
        return f"{table['seconds']} s of wall time in one launch"
    return (f"{table['total_seconds']} s of wall time over the {len(launches)} launches {of}into this folder "
            f"({ledger}; this last one {table['seconds']} s, {table.get('new_jobs', 0)} new jobs)")


def verdicts_section(table: dict[str, Any]) -> list[str]:
    """The verdicts over the root seeds (``app.experiments.ablation_verdicts``), claims first."""
    from app.experiments.report import bar_text, verdict_cell, verdict_mark

    entries = table.get("verdicts") or ablation_verdicts(table)
    lines = ["", "## Verdicts over the root seeds", "",
             "Each seed's mean is one unit, paired by root seed; 95 % percentile bootstrap intervals "
             "(`scipy.stats.bootstrap`); held / not held where the interval lies strictly on one side of the bar, "
             "unresolved where it touches or straddles it (docs/claims.md). \"Memory matters\" is claimed only "
             "against `features-only` (the same W_in, tanh and 400 units with W = 0 and leak 1: the reservoir's "
             "features without its memory); the other controls are shown beside it.", "",
             "| method | verdict on | seeds | tested quantity | value [95 % interval] | bar | verdict |",
             "|---|---|---|---|---|---|---|"]
    for shown in (True, False):
        for e in entries:
            if e["is_claim"] == shown:
                note = f" ({e['note']})" if e.get("note") else ""
                lines.append(f"| {e['method']} | {'' if shown else '*shown:* '}{e['claim']} | {e['seeds']} | "
                             f"{e['tested']}{note} | {verdict_cell(e)} | {bar_text(e)} | {verdict_mark(e)} |")
    return lines


def write_ablation(out: Path, table: dict[str, Any]) -> None:
    """``ablation.json`` (with its verdicts) and ``ablation.md``; also what re-renders a saved table."""
    table["verdicts"] = ablation_verdicts(table)
    atomic_write_bytes(out / "ablation.json", (json.dumps(table, indent=2) + "\n").encode())
    atomic_write_bytes(out / "ablation.md", (render(table) + "\n").encode())


def render(table: dict[str, Any]) -> str:
    rows = table["variants"]
    plan = table["plan"]
    lines = ["# What each of the lab's changes buys: the ablation", "",
             *([f"Made by `{table['command']}`.", ""] if table.get("command") else []),
             f"Root seeds {', '.join(map(str, table['seeds']))}; {_time(table)}; {table['jobs']} distinct "
             "jobs (finished ones are kept in runs/jobs, so a rerun into the same folder runs only what is new). "
             f"Per root seed: INASY learns {plan['learn_e1_steps']} steps in E1 and {plan['learn_e3_steps']} in E3, "
             f"demonstrations of {plan['demo_steps']} steps; {plan['networks']} networks per configuration"
             + ("" if plan.get("timescales", True) else " (RECNA1 only: RECNA2 and RECNA3 not fitted)") + " tested "
             f"{plan['short_test_steps']} steps in E2 (RECNA1 also in E1), {plan['e3_networks']} RECNA1 networks "
             f"tested {plan['e3_test_steps']} steps in E3; INASY as many runs of each. Every random role is a named "
             "child of the root seed (app/seeds.py). Interval: " + table["interval"] + ".", "",
             "| variant | what it is |", "|---|---|"]
    lines += [f"| {r['name']} | {r['what']} |" for r in rows]
    lines += ["", "## The students", "", "Mean over root seeds [95 % interval]. Collisions and captures are per 10,000 "
              "steps (E1, E2) and per 100,000 steps (E3); roughness is the mean absolute change of the turn per step; "
              "coverage the fraction of free grid cells visited in one test; NMSE in-sample is eq. (5) against the "
              "targets fitted (what the paper reports), held out against the recorded commands of a second E1 "
              "demonstration by the same teacher.", ""]
    lines += _table(rows, STUDENT, "metrics")
    lines += ["", "## The teachers (INASY, the same tests)", ""]
    lines += _table([r for r in rows if r["name"] in ("paper", "lab")], TEACHER, "metrics", "teachers of")
    lines += verdicts_section(table)
    lines += ["", "## What each change buys: the difference from its base method, paired by root seed", "",
              "`paper+X` minus `paper`, `lab-X` minus `lab`, a memory control (`memoryless`, `features-only`, "
              "`delay-line-10`, `delay-line-30`, and their `-lab` forms) minus RECNA1 of its method; an interval "
              "that excludes 0 is a difference these seeds resolve.", ""]
    lines += _table([{**r, "name": f"{r['name']} - {r['against']}"} for r in rows if "against" in r], STUDENT,
                    "differences", "difference")
    paired = [r for r in rows if "timescales: E2 collisions RECNA1 - RECNA2" in r["metrics"]]
    if paired:     # absent from a run that fitted RECNA1 alone (AblationPlan.timescales False)
        lines += ["", "## The paper's timescale claim, paired", "",
                  "Network k of RECNA1, RECNA2 and RECNA3 is built from the same random draws (RECNA1 and RECNA2 "
                  "have the same W and W_in, only the leak rates differ; RECNA3 has 600 units, so its draws share "
                  "only the stream). The paper: E2 collisions 6.3 / 4.7 / 3.5, in-sample NMSE 0.786 / 0.774 / 0.758; "
                  "a positive difference is the order the paper reports.", ""]
        lines += _table(paired, TIMESCALES, "metrics")
    else:
        lines += ["", "RECNA1 alone was fitted (no RECNA2 and RECNA3): no paired timescale metrics in this run."]
    lines += why_section(rows)
    return "\n".join(lines)


#: The measures that say why, per E3 run (``app.loop.diagnosis``), for the students and the teachers.
WHY = ("target in view (fraction of steps)", "sightings per 100k", "sightings captured within 200 steps per 100k",
       "collisions within 20 steps after a capture per 100k", "steps in loops (window 100, fraction)",
       "steps in loops (window 1000, fraction)")


def why_section(rows: list[dict]) -> list[str]:
    """The E3 runs' measures that say why (absent from a table made before they were recorded)."""
    with_why = [r for r in rows if f"E3 {WHY[0]}" in r["metrics"]]
    if not with_why:
        return []
    return ["", "## Why: what the E3 runs did (app/loop/diagnosis.py, docs/attribution.md)", "",
            "A sighting begins when a target comes into view after 10 steps without one (or right after a capture); "
            "P(capture within 200 steps | a sighting) is the second count over the first. A step is in a loop when "
            "the robot returns to a grid cell (one robot diameter) it was in at most the window's steps before.", "",
            *_table(with_why, tuple(f"E3 {n}" for n in WHY), "metrics"), "",
            *_table([r for r in with_why if r["name"] in ("paper", "lab")], tuple(f"E3 INASY {n}" for n in WHY),
                    "metrics", "teachers of")]
