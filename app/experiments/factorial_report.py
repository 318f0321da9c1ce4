"""``factorial.md``: the factorial's cells, effects and target, rendered from ``factorial.json`` alone."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from app.experiments.ablation_report import _digits, _time, cell
from app.experiments.report import verdict_cell, verdict_mark

LEARNER_FACTORS = ("learner", "labels", "input-scaling", "hard-turns")
from recna_files.fileio import atomic_write_bytes

WHY = ("target in view (fraction of steps)", "sightings per 100k", "sightings captured within 200 steps per 100k",
       "collisions within 20 steps after a capture per 100k", "steps in loops (window 100, fraction)",
       "steps in loops (window 1000, fraction)")
CONVENTIONS = (
    "Per root seed, with l_i in {0, 1} the level of factor i and s_i = 2 l_i - 1 (k factors, 2^k cells): the "
    "**main effect** of i is the mean over the cells with i on minus the mean over those with it off, "
    "sum_c s_i y_c / 2^(k-1); the **two-way interaction** of i and j is half the difference of i's simple effects "
    "with j on and with j off (each averaged over the other factors), sum_c s_i s_j y_c / 2^(k-1) (for "
    "y = a l_i + b l_j + g l_i l_j it is g / 2, and the main effect of i is a + g / 2); a **simple effect** of i is "
    "the cell with i on minus the cell with it off at one setting of the others. Each is computed per root seed "
    "and bootstrapped over the seeds (paired by construction). Label: \"> 0\" or \"< 0\" where the 95 % interval "
    "excludes 0 on that side, \"includes 0\" where it does not.")


def write_factorial(out: Path, table: dict[str, Any]) -> None:
    atomic_write_bytes(out / "factorial.json", (json.dumps(table, indent=2) + "\n").encode())
    atomic_write_bytes(out / "factorial.md", (render(table) + "\n").encode())


def _effect(stat: dict[str, Any] | None, name: str) -> str:
    return "-" if stat is None else f"{cell(stat, _digits(name))} {stat['label']}"


def _header(first: str, names: list[str]) -> list[str]:
    return [f"| {first} | " + " | ".join(names) + " |", "|---|" + "---|" * len(names)]


def _cells_section(table: dict[str, Any]) -> list[str]:
    rows = table["cells"]
    names = ("E3 captures per 100k", "E3 INASY captures per 100k", "E3 collisions per 100k", "E3 INASY collisions per 100k")
    lines = ["## The cells", "", "Mean over root seeds [95 % interval]; INASY is the cell's teacher (the paper's: the "
             "escape side as conditioning leaves it; the lab's: a fixed escape side) on the same test streams. "
             "\"ablation variant\": the variant of `recna study ablation` whose E3 jobs the cell's are.", "",
             "| cell | ablation variant | teacher | seeds | " + " | ".join(names) + " |", "|---|---|---|---|" + "---|" * len(names)]
    for row in rows:
        lines.append(f"| {row['name']} | {row['variant'] or '-'} | {row['teacher']}'s | {row['seeds']} | "
                     + " | ".join(cell(row["metrics"].get(n), _digits(n)) for n in names) + " |")
    why = [n for n in WHY if f"E3 {n}" in rows[0]["metrics"]]
    if why:
        lines += ["", "What the E3 runs did (app/loop/diagnosis.py, docs/attribution.md), the students and, last, "
                  "the teachers:", "", *_header("runs of", why)]
        for row in rows:
            lines.append(f"| {row['name']} | " + " | ".join(cell(row["metrics"][f"E3 {n}"], _digits(n)) for n in why) + " |")
        for side in ("paper", "lab"):
            row = next((r for r in rows if r["teacher"] == side), None)
            if row:
                lines.append(f"| INASY, the {side}'s teacher | "
                             + " | ".join(cell(row["metrics"][f"E3 INASY {n}"], _digits(n)) for n in why) + " |")
    return lines


def _effects_section(table: dict[str, Any]) -> list[str]:
    student = [m for m in table["metrics"] if "INASY" not in m]
    lines = ["", "## Main effects and two-way interactions (the students)", "", CONVENTIONS, "",
             *_header("effect", student)]
    for e in table["effects"]:
        lines.append(f"| {e['name']} | " + " | ".join(_effect(e["metrics"].get(m), m) for m in student) + " |")
    teacher = [e for e in table["effects"] if e["on_teacher"]]
    if teacher:
        names = [m for m in table["metrics"] if "INASY" in m]
        lines += ["", "On the teachers (only a factor that changes the teacher moves them):", "", *_header("effect", names)]
        lines += [f"| {e['name']} | " + " | ".join(_effect(e["metrics"].get(m), m) for m in names) + " |" for e in teacher]
    lines += ["", "### Simple effects: each factor at each setting of the others", "", *_header("simple effect", student)]
    lines += [f"| {e['name']} | " + " | ".join(_effect(e["metrics"].get(m), m) for m in student) + " |"
              for e in table["simple_effects"]]
    return lines


def _target_section(table: dict[str, Any]) -> list[str]:
    lines = ["", "## The target: captures >= 0.9 x the teachers', collisions <= 2 x theirs", "",
             "Pooled over the root seeds: the ratio of the means where the teachers' interval excludes 0, else the "
             "difference (app/experiments/verdicts.py `against_reference`); a cell meets the target where both are "
             "held. \"paper's learner\": commanded labels, input scaling 1, no target transformation.", "",
             "| cell | paper's learner | captures: tested | value [95 % interval] | verdict | collisions: tested | "
             "value [95 % interval] | verdict | target |", "|---|---|---|---|---|---|---|---|---|"]
    for t in table["target"]:
        c, k = t["captures"], t["collisions"]
        note = lambda e: f" ({e['note']})" if e.get("note") else ""   # noqa: E731
        lines.append(f"| {t['cell']} | {'yes' if t['paper_learner'] else 'no'} | {c['tested']}{note(c)} > {c['bar']:g} | "
                     f"{verdict_cell(c)} | {verdict_mark(c)} | {k['tested']}{note(k)} < {k['bar']:g} | {verdict_cell(k)} | "
                     f"{verdict_mark(k)} | {'**met**' if t['met'] else 'not met'} |")
    met = table["target_met_by_paper_learner"]
    lines += ["", ("With the paper's learner the target is met by: " + ", ".join(met) + ".") if met else
              "No cell with the paper's learner meets the target on these root seeds."]
    learner = [e for e in table["simple_effects"] if e["factor"] in LEARNER_FACTORS]
    if learner:
        names = ("E3 captures per 100k", "E3 collisions per 100k")
        lines += ["", "What the learner's changes add at each teacher-and-exploration setting (their simple effects, "
                  "paired by root seed; from the table above):", "", *_header("simple effect", list(names))]
        lines += [f"| {e['name']} | " + " | ".join(_effect(e["metrics"].get(m), m) for m in names) + " |" for e in learner]
    return lines


def render(table: dict[str, Any]) -> str:
    plan = table["plan"]
    wall = _time(table, "runs/factorial_launches.json", "of a factorial ")
    lines = ["# The factorial: the teacher, the exploration and the learner in E3", "",
             *([f"Made by `{table['command']}`.", ""] if table.get("command") else []),
             f"Root seeds {', '.join(map(str, table['seeds']))}; {wall}; {table['jobs']} distinct jobs (E3 "
             "only; kept in runs/jobs with the ablation's, so a rerun into the same folder runs only what is new). Per "
             f"root seed: INASY learns {plan['learn_e3_steps']} steps in E3, demonstrations of {plan['demo_steps']} "
             f"steps; {plan['e3_networks']} RECNA1 networks per cell, each tested {plan['e3_test_steps']} steps in E3, "
             "and INASY as many runs of each teacher on the same test streams. Interval: " + table["interval"] + ".", "",
             "| factor | on: the lab's changes (off: the paper's) |", "|---|---|",
             *[f"| {f['name']} | {f['what']} |" for f in table["factors"]], "",
             "A cell is the paper's method with the changes of the factors named in it; changes no factor names "
             "stay the paper's.", ""]
    lines += _cells_section(table) + _effects_section(table) + _target_section(table)
    return "\n".join(lines)
