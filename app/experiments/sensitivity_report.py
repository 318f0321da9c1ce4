"""``sensitivity.md``: each setting's verdicts, the flip table, and the metrics behind them."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from app.experiments.ablation_report import cell
from app.experiments.report import bar_text, verdict_cell
from recna_files.fileio import atomic_write_bytes

SHORT = {"held": "held", "not held": "**not held**", "unresolved": "unres."}
#: (column, variant, metric) of the metrics table: the teachers (INASY of the paper's method: the
#: E3 teacher without the escape rule), then each method's RECNA1.
COLUMNS = (("INASY E1 coll./10k", "paper", "E1 INASY collisions per 10k"),
           ("INASY E2 coll./10k", "paper", "E2 INASY collisions per 10k"),
           ("INASY E3 capt./100k (paper's teacher)", "paper", "E3 INASY captures per 100k"),
           ("INASY E3 coll./100k (paper's teacher)", "paper", "E3 INASY collisions per 100k"),
           ("INASY E3 capt./100k (lab's teacher)", "lab", "E3 INASY captures per 100k"),
           ("INASY E3 coll./100k (lab's teacher)", "lab", "E3 INASY collisions per 100k"),
           *((f"{m} {label}", m, metric) for m in ("paper", "lab")
             for label, metric in (("E1 coll./10k", "E1 collisions per 10k"), ("E2 coll./10k", "E2 collisions per 10k"),
                                   ("E2 coll./10k RECNA2", "E2 collisions per 10k, RECNA2"),
                                   ("E2 coll./10k RECNA3", "E2 collisions per 10k, RECNA3"),
                                   ("E3 capt./100k", "E3 captures per 100k"),
                                   ("E3 coll./100k", "E3 collisions per 100k"),
                                   ("E1 roughness", "E1 roughness (deg/step)"),
                                   ("E1 shadow roughness", "E1 shadow teacher's roughness on the student's path "
                                                           "(deg/step)"))))


def write_sensitivity(out: Path, table: dict[str, Any]) -> None:
    """``sensitivity.json`` and ``sensitivity.md`` (also what re-renders a saved table)."""
    atomic_write_bytes(out / "sensitivity.json", (json.dumps(table, indent=2) + "\n").encode())
    atomic_write_bytes(out / "sensitivity.md", (render(table) + "\n").encode())


def _time(table: dict[str, Any]) -> str:
    """The wall time of every launch into the folder (``runs/launches.json``)."""
    n = len(table.get("launches") or [None])
    return (f"{table.get('total_seconds', table['seconds'])} s of wall time in {n} launch{'es' if n > 1 else ''} "
            f"into this folder (runs/launches.json; the last {table['seconds']} s)")


def render(table: dict[str, Any]) -> str:
    results, base = table["results"], table["plan"]["base"]
    names = [r["setting"]["name"] for r in results]
    lines = ["# Sensitivity to the choices the paper never states", "",
             *([f"Made by `{table['command']}`.", ""] if table.get("command") else []),
             f"Root seeds {', '.join(map(str, table['seeds']))}; {_time(table)}. Each setting is an ablation of the "
             "paper's method and the lab's (`recna study ablation`'s engine, its folder beside the name) with one "
             f"choice changed: per root seed INASY learns {base['learn_e1_steps']} steps in E1 and "
             f"{base['learn_e3_steps']} in E3, demonstrations of {base['demo_steps']} steps; {base['networks']} networks "
             f"per configuration tested {base['short_test_steps']} steps in E1 and E2 (RECNA1, "
             + ("RECNA2 and RECNA3 in E2" if base.get("timescales", True) else "RECNA2 and RECNA3 not fitted")
             + f"), {base['e3_networks']} RECNA1 networks tested {base['e3_test_steps']} steps in E3; INASY as many runs "
             "of each. Interval: " + table["interval"] + ".", "",
             "| setting | what it changes | folder | new jobs in this launch |", "|---|---|---|---|"]
    lines += [f"| {r['setting']['name']} | {r['setting']['what']} | `{r['folder']}` | {r['new_jobs']} |" for r in results]
    lines += ["", "## Which verdicts flip", "",
              "A verdict of a setting that differs from the default setting's (held / not held / unresolved, "
              "`app/experiments/verdicts.py`: held where the 95 % interval lies strictly on the claim's side of the bar, "
              "unresolved where it touches or straddles it).", ""]
    if table["flips"]:
        lines += ["| setting | method | claim | default | this setting |", "|---|---|---|---|---|"]
        by_key = {(r["setting"]["name"], e["method"], e["claim"]): e for r in results for e in r["verdicts"]}
        first = {(e["method"], e["claim"]): e for e in results[0]["verdicts"]}
        for f in table["flips"]:
            now, ref = by_key[f["setting"], f["method"], f["claim"]], first[f["method"], f["claim"]]
            lines.append(f"| {f['setting']} | {f['method']} | {f['claim']} | {SHORT[f['default']]}: {verdict_cell(ref)} | "
                         f"{SHORT[f['now']]}: {verdict_cell(now)} |")
    else:
        lines.append("No verdict differs from the default setting's.")
    lines += ["", "## Every verdict, setting by setting", "",
              "| method | claim | " + " | ".join(names) + " |", "|---|---|" + "---|" * len(names)]
    claims = [(e["method"], e["claim"]) for e in results[0]["verdicts"]]
    verdicts = {(r["setting"]["name"], e["method"], e["claim"]): e["verdict"] for r in results for e in r["verdicts"]}
    for method, claim in claims:
        lines.append(f"| {method} | {claim} | " + " | ".join(SHORT.get(verdicts.get((n, method, claim)), "-")
                                                           for n in names) + " |")
    lines += ["", "## The tested quantities, setting by setting", "",
              "Each claim's tested quantity with its 95 % interval (a ratio to INASY's, or a paired difference) and "
              "its bar.", "", "| setting | method | claim | value [95 % interval] | bar | verdict |", "|---|---|---|---|---|---|"]
    for r in results:
        lines += [f"| {r['setting']['name']} | {e['method']} | {e['claim']} | {verdict_cell(e)} | {bar_text(e)} | "
                  f"{SHORT[e['verdict']]} |" for e in r["verdicts"]]
    lines += ["", "## The teachers and the students, setting by setting", "",
              "Mean over root seeds [95 % interval]; collisions and captures per 10,000 steps (E1, E2) and per 100,000 "
              "(E3); the students are RECNA1 unless named; roughness in deg/step.", ""]
    for part in (COLUMNS[:6], COLUMNS[6:14], COLUMNS[14:]):
        lines += ["| setting | " + " | ".join(c[0] for c in part) + " |", "|---|" + "---|" * len(part)]
        for r in results:
            lines.append(f"| {r['setting']['name']} | " + " | ".join(
                cell(r["variants"].get(m, {}).get(metric), 2 if "rough" in label else 1) for label, m, metric in part) + " |")
        lines.append("")
    return "\n".join(lines).rstrip()
