"""The report of ``recna study behaviours``: behaviours.md, behaviours.json and behaviours.png.

Capacity is judged by :mod:`app.experiments.behaviours_capacity` (95 % bootstrap intervals over
root seeds, paired, ``verdicts.py``): per size, setting and k, each of the first k behaviours'
task measure relative to solo against ``plan.hold_ratio``. The other tables give the mean and
the SD over seeds (n - 1).
"""

from __future__ import annotations

import io
import json
from pathlib import Path
from typing import Any

import numpy as np

from app.behaviours import parse_behaviour
from app.experiments.behaviours_capacity import capacity_curve, floor, holds_up_to
from recna_files.fileio import atomic_write_bytes

MEASURES = ("task", "collisions_per_10k", "nmse_vs_supervisor", "nmse_vs_supervisor_single", "wall_mean", "wall_sd")
SETTINGS = ("trained", "unseen")


def _stats(values: list) -> tuple[float, float]:
    array = np.asarray([v for v in values if v is not None], dtype=np.float64)
    if array.size == 0:
        return float("nan"), float("nan")
    return float(array.mean()), float(array.std(ddof=1)) if array.size > 1 else 0.0


def summarise(study: dict[str, Any]) -> dict[str, Any]:
    """Cells (mean, SD over seeds per size, readout, k, behaviour, setting), the capacity curves
    with their verdicts, each size's summary and the floor."""
    rows, names, ratio = study["rows"], study["behaviours"], study["plan"]["hold_ratio"]
    groups: dict[tuple, list[dict]] = {}
    for r in rows:
        groups.setdefault((r["size"], r["readout"], r["k"], r["behaviour"], r["setting"]), []).append(r)
    cells = {key: {m: _stats([r.get(m) for r in chosen]) for m in MEASURES if m in chosen[0]} | {"n": len(chosen)}
             for key, chosen in groups.items()}
    sizes = sorted({r["size"] for r in rows if r["size"] is not None})
    curves = [point for size in sizes for setting in SETTINGS
              for point in capacity_curve(rows, names, size, setting, ratio)]
    capacity = {setting: {size: holds_up_to([p for p in curves if p["size"] == size and p["setting"] == setting])
                          for size in sizes} for setting in SETTINGS}
    floors = [entry for size in sizes for setting in SETTINGS for entry in floor(rows, names, size, setting, ratio)]
    return {"cells": cells, "curves": curves, "capacity": capacity, "floor": floors, "sizes": sizes, "rows": rows}


def write_report(out: Path, study: dict[str, Any]) -> dict[str, Any]:
    """Write the three files; return what the command prints (the capacity per size, file names)."""
    summary = summarise(study)
    figure = _figure(out, summary, study["plan"]["hold_ratio"])
    extra = {"capacity": {setting: {str(s): c for s, c in by.items()} for setting, by in summary["capacity"].items()},
             "curves": summary["curves"], "floor": summary["floor"], "figure": figure,
             "cells": [{"size": k[0], "readout": k[1], "k": k[2], "behaviour": k[3], "setting": k[4], **v}
                       for k, v in sorted(summary["cells"].items(), key=lambda kv: str(kv[0]))]}
    atomic_write_bytes(out / "behaviours.json", json.dumps({**study, **extra}, indent=1, default=_plain).encode())
    atomic_write_bytes(out / "behaviours.md", _markdown(study, summary, figure).encode())
    return {k: extra[k] for k in ("capacity", "figure")}


def _plain(value):
    if isinstance(value, (np.floating, np.integer)):
        return value.item()
    raise TypeError(type(value).__name__)


def _fmt(pair: tuple[float, float], digits: int = 3) -> str:
    mean, sd = pair
    return "-" if np.isnan(mean) else f"{mean:.{digits}g} ({sd:.2g})"


def _interval(entry: dict) -> str:
    value = "-" if entry["value"] is None else f"{entry['value']:.2f}"
    if entry["interval"] is None:
        return value
    low, high = entry["interval"]
    word = "" if "ratio" in entry["tested"] else " (diff.)"
    return f"{value} [{low:.2f}, {high:.2f}]{word}"


def _markdown(study, summary, figure: str | None) -> str:
    plan, names = study["plan"], study["behaviours"]
    focus = plan["focus_size"]
    unseen = ", ".join(f"{a} -> {b}" for a, b in plan["unseen_worlds"])
    lines = ["# How many behaviours can one reservoir learn?", "",
             f"`recna study behaviours`: behaviours {', '.join(names)} (added in this order); reservoir sizes "
             f"{', '.join(map(str, summary['sizes']))}; root seeds {', '.join(map(str, plan['seeds']))} at {focus} "
             f"units" + (f", the first {plan['other_seeds']} at the other sizes" if plan["other_seeds"] else "") + "; "
             f"{plan['demo_steps']:,}-step demonstrations (labels averaged over {plan['label_samples']} sensings), "
             f"{plan['test_steps']:,}-step closed-loop tests in the behaviour's own world and in one it was not "
             f"trained in ({unseen}), context scale {plan['context_scale']:g}, input scaling "
             f"{plan['input_scaling']:g}, student drift {plan['student_drift_deg']:g} degrees.", "",
             f"Command: `{study.get('command') or 'recna study behaviours'}`. Wall time {study['total_seconds']} s over "
             f"{len(study['launches'])} launch(es) (this one {study['seconds']} s, {study['new_jobs']} new jobs).", "",
             "*shared*: one readout of the first k behaviours; *separate*: one readout per behaviour on the same "
             "context reservoir; *solo*: the behaviour learned alone by a reservoir of the same size without context "
             "inputs; *supervisor*: the behaviour's own supervisor on the same test streams. Task measures: "
             + "; ".join(f"{n}: {parse_behaviour(n).task_measure}" for n in names) + ".", "",
             "## Capacity", "",
             f"Each behaviour's task measure relative to solo (ratio of the means over root seeds, paired) with its "
             f"95 % bootstrap interval; **holds k**: every one of the first k intervals lies above "
             f"{plan['hold_ratio']:g}; **fails**: one lies below; else **unresolved**. (diff.): solo's interval "
             f"touches 0, judged on shared - {plan['hold_ratio']:g} x solo against 0.", "",
             "| size | seeds | trained world: holds | first fail | unresolved k | unseen world: holds | first fail | "
             "unresolved k |", "|---|---|---|---|---|---|---|---|"]
    for size in summary["sizes"]:
        c = [summary["capacity"][s][size] for s in SETTINGS]
        seeds = next((p["seeds"] for p in summary["curves"] if p["size"] == size), [])
        lines.append(f"| {size} | {len(seeds)} | " + " | ".join(
            f"{x['holds']} of {x['tested']} | {x['first_fail'] or '-'} | {', '.join(map(str, x['unresolved'])) or '-'}"
            for x in c) + " |")
    for setting in SETTINGS:
        lines += ["", f"### The curve, {setting} world", "", "| size | k | verdict | each behaviour / solo [95 %] |",
                  "|---|---|---|---|"]
        for p in (p for p in summary["curves"] if p["setting"] == setting):
            per = "; ".join(f"{q['behaviour']} {_interval(q)}" for q in p["parts"])
            lines.append(f"| {p['size']} | {p['k']} | {p['verdict']} | {per} |")
    lines += _floor_lines(summary, plan)
    lines += _nmse_lines(summary, names)
    lines += ["", f"## Every behaviour at {focus} units, trained world", "",
              "Mean (SD over seeds). NMSE against the supervisor's mean command over fresh sensings of the student's "
              "own states, and against its command on the one sensing the student acted on.", "",
              "| behaviour | readout | k | task | collisions / 10k | NMSE vs mean command | NMSE vs one sensing | "
              "wall mean | wall SD |", "|---|---|---|---|---|---|---|---|---|"]
    for (size, readout, k, name, setting), cell in sorted(
            summary["cells"].items(), key=lambda kv: (names.index(kv[0][3]), kv[0][1], kv[0][2])):
        if size in (focus, None) and setting == "trained":
            lines.append(f"| {name} | {readout} | {k} | {_fmt(cell['task'])} | {_fmt(cell['collisions_per_10k'])} | "
                         f"{_fmt(cell['nmse_vs_supervisor'])} | {_fmt(cell['nmse_vs_supervisor_single'])} | "
                         f"{_fmt(cell.get('wall_mean', (np.nan, 0)))} | {_fmt(cell.get('wall_sd', (np.nan, 0)))} |")
    lines += _switch_lines(study, plan)
    if figure:
        lines += ["", f"![the worst behaviour's task measure / solo against k]({figure})"]
    return "\n".join(lines) + "\n"


def _floor_lines(summary, plan) -> list[str]:
    lines = ["", "## The floor: solo students against their supervisors", "",
             f"Each behaviour's solo task measure / its supervisor's on the same test streams [95 %], against "
             f"{plan['hold_ratio']:g}.", "", "| size | world | behaviour | supervisor | solo | solo / supervisor | verdict |",
             "|---|---|---|---|---|---|---|"]
    for f in summary["floor"]:
        lines.append(f"| {f['size']} | {f['setting']} | {f['behaviour']} | {f['supervisor_mean']:.3g} | "
                     f"{f['solo_mean']:.3g} | {_interval(f)} | {f['verdict']} |")
    return lines


def _nmse_lines(summary, names) -> list[str]:
    lines = ["", "## Imitation: closed-loop NMSE against the supervisor (trained world)", "",
             "Median over seeds (a follower that loses its wall in one seed dominates a mean) of the NMSE of the "
             "driven turn against the supervisor's mean command over fresh sensings of the driver's own states "
             "(*mean*) and against its command on the one sensing the driver acted on (*one*); *shared K*: the "
             "readout of all the behaviours; *supervisor*: the supervisor itself measured the same way.", "",
             "| size | behaviour | solo: mean | solo: one | shared K: mean | supervisor: mean | supervisor: one |",
             "|---|---|---|---|---|---|---|"]
    rows = summary["rows"]

    def median(size, readout, name, measure) -> str:
        values = [r[measure] for r in rows if r["setting"] == "trained" and r["behaviour"] == name
                  and r["readout"] == readout and r[measure] is not None
                  and (readout == "supervisor" or (r["size"] == size and (readout == "solo" or r["k"] == len(names))))]
        return f"{np.median(values):.2f}" if values else "-"

    for size in summary["sizes"]:
        for name in names:
            lines.append(f"| {size} | {name} | {median(size, 'solo', name, 'nmse_vs_supervisor')} | "
                         f"{median(size, 'solo', name, 'nmse_vs_supervisor_single')} | "
                         f"{median(size, 'shared', name, 'nmse_vs_supervisor')} | "
                         f"{median(size, 'supervisor', name, 'nmse_vs_supervisor')} | "
                         f"{median(size, 'supervisor', name, 'nmse_vs_supervisor_single')} |")
    return lines


def _switch_lines(study, plan) -> list[str]:
    switches = study["switches"]
    if not switches:
        return []
    lines = ["", f"## Switching ({switches[0]['size']} units, all {len(study['behaviours'])} behaviours)", "",
             f"Driven {plan['switch_before']} steps as the first behaviour in the second's world, then switched. "
             f"Steps until the state decoder names the new behaviour for {plan['settle_window']} steps in a row "
             f"(state); into a wall follower, until its wall stays within 25 % of the set point as long "
             f"(behaviour), into seek until its first capture (behaviour); '-' never within {plan['switch_after']} steps. Mean over seeds where it came, with how "
             "many seeds it came in.", "",
             "| from | to | state | behaviour | decoded correctly before the switch |", "|---|---|---|---|---|"]
    pairs = sorted({(s["from"], s["to"]) for s in switches},
                   key=lambda p: (study["behaviours"].index(p[0]), study["behaviours"].index(p[1])))
    for a, b in pairs:
        chosen = [s for s in switches if (s["from"], s["to"]) == (a, b)]
        cols = []
        for keys in (("state_steps",), ("wall_steps", "capture_steps")):
            key = next((k for k in keys if k in chosen[0]), None)
            values = [s[key] for s in chosen if s.get(key) is not None] if key else []
            cols.append("" if key is None else
                        (f"{np.mean(values):.0f} ({len(values)}/{len(chosen)})" if values else f"- (0/{len(chosen)})"))
        before = np.mean([s["decoded_before"] for s in chosen])
        lines.append(f"| {a} | {b} | {cols[0]} | {cols[1]} | {100 * before:.0f} % |")
    return lines


#: The figure's top: an interval above it (a solo student that fails in the unseen world) is cut there.
Y_TOP = 2.0


def _figure(out: Path, summary, ratio: float) -> str | None:
    try:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:                      # the 'plots' extra is not installed
        return None
    fig, axes = plt.subplots(1, 2, figsize=(11, 3.8))
    sizes = summary["sizes"]
    for ax, setting in zip(axes, SETTINGS):
        for i, size in enumerate(sizes):
            curve = [p for p in summary["curves"] if p["size"] == size and p["setting"] == setting]
            if not curve:
                continue
            worst = [min(p["parts"], key=lambda q: np.inf if q["value"] is None else q["value"]) for p in curve]
            values = np.array([w["value"] if w["value"] is not None else np.nan for w in worst], float)
            low = [w["interval"][0] if w["interval"] and "ratio" in w["tested"] else v for w, v in zip(worst, values)]
            high = [w["interval"][1] if w["interval"] and "ratio" in w["tested"] else v for w, v in zip(worst, values)]
            low, high = np.minimum(low, Y_TOP), np.minimum(high, Y_TOP)     # a bar past the top is drawn to it
            ks = np.array([p["k"] for p in curve], float) + 0.08 * (i - (len(sizes) - 1) / 2)
            shown = np.minimum(values, Y_TOP)
            line = ax.errorbar(ks, shown, yerr=[shown - low, high - shown], marker="o", capsize=3, label=f"{size} units")
            clipped = [(k, Y_TOP) for k, w in zip(ks, worst) if w["interval"] and w["interval"][1] > Y_TOP]
            if clipped:
                ax.plot(*zip(*clipped), marker="^", linestyle="none", color=line[0].get_color())
        ax.axhline(ratio, color="grey", linewidth=0.8, linestyle="--")
        ax.set_ylim(0, Y_TOP * 1.05)
        ax.set_xlabel("behaviours in one readout")
        ax.set_ylabel("task / solo")
        ax.set_title(f"worst behaviour's task / solo [95 %], {setting} world\n(^: interval runs above {Y_TOP:g})",
                     fontsize=10)
    axes[0].legend(fontsize=8)
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=100, bbox_inches="tight")
    plt.close(fig)
    atomic_write_bytes(out / "behaviours.png", buf.getvalue())
    return "behaviours.png"
