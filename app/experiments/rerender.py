"""Re-render saved runs' verdicts and reports from their ``results.json`` / ``ablation.json``.

Nothing is run: every claim is judged again (``app.experiments.claims``,
``app.experiments.ablation_verdicts``) from the numbers a run saved, and its reports are
rewritten (atomically). A folder is recognised by what it holds:

- ``ablation.json``: a ``recna study ablation`` folder (``ablation.json`` gains its verdicts,
  ``ablation.md`` is rewritten);
- ``factorial.json``: a ``recna study ablation --factors`` folder (``factorial.md`` is rewritten;
  a folder may hold it beside ``ablation.json``);
- ``seeds.json``: a ``recna reproduce --seeds`` folder (each ``seed_S`` as below, then
  ``seeds.md``, ``seeds.json`` and ``verdicts.json``);
- ``results.json`` with ``methods``: a ``recna reproduce`` folder (each ``<method>/results.json``
  and ``report.md``, then the side-by-side ``results.json`` and ``report.md``).

    python -m app.experiments.rerender docs/reproduce docs/seeds docs/ablation
"""

from __future__ import annotations

import json
import sys
from pathlib import Path
from typing import Any

from recna_files.fileio import atomic_write_bytes


def _write_json(path: Path, data: Any) -> None:
    from app.experiments.reproduce import _jsonable

    atomic_write_bytes(path, (json.dumps(data, indent=2, default=_jsonable) + "\n").encode())


def rerender_reproduce(folder: Path) -> dict[str, Any]:
    """Judge every method's saved results again and rewrite its reports; returns the combined results."""
    from app.experiments.claims import judge
    from app.experiments.report import render
    from app.experiments.side_by_side import render as render_side_by_side

    combined = json.loads((folder / "results.json").read_text())
    for method, results in combined["methods"].items():
        results["claims"] = judge(results)
        own = folder / method
        if (own / "results.json").exists():
            _write_json(own / "results.json", results)
            atomic_write_bytes(own / "report.md", render(results, results.get("figures", [])).encode())
    _write_json(folder / "results.json", combined)
    atomic_write_bytes(folder / "report.md", (render_side_by_side(combined) + "\n").encode())
    return combined


def rerender_seeds(folder: Path) -> None:
    from app.experiments.plan import Plan
    from app.experiments.seeds import write_seeds_reports

    order = [int(s) for s in json.loads((folder / "seeds.json").read_text())]
    runs = {s: rerender_reproduce(folder / f"seed_{s}") for s in order}
    plan = Plan.from_dict(next(iter(runs[order[0]]["methods"].values()))["plan"])
    write_seeds_reports(folder, runs, plan)


def rerender_ablation(folder: Path) -> None:
    from app.experiments.ablation_report import write_ablation

    write_ablation(folder, json.loads((folder / "ablation.json").read_text()))


def rerender(folder: Path) -> str:
    """Re-render one folder (its kind recognised by its files); a line saying what was done."""
    factorial = (folder / "factorial.json").exists()
    if factorial:
        from app.experiments.factorial_report import write_factorial

        write_factorial(folder, json.loads((folder / "factorial.json").read_text()))
    if (folder / "ablation.json").exists():
        rerender_ablation(folder)
        return f"{folder}: ablation.md and ablation.json's verdicts" + (" and factorial.md" if factorial else "") + " re-rendered"
    if factorial:
        return f"{folder}: factorial.md re-rendered"
    if (folder / "seeds.json").exists():
        rerender_seeds(folder)
        return f"{folder}: every seed's reports, seeds.md, seeds.json and verdicts.json re-rendered"
    if (folder / "results.json").exists() and "methods" in json.loads((folder / "results.json").read_text()):
        rerender_reproduce(folder)
        return f"{folder}: every method's report and results re-rendered"
    raise ValueError(f"{folder}: no ablation.json, factorial.json, seeds.json or side-by-side results.json to re-render")


def main(argv: list[str]) -> int:
    if not argv or any(a.startswith("-") for a in argv):
        print("usage: python -m app.experiments.rerender DIR [DIR ...]", file=sys.stderr)
        return 2
    for arg in argv:
        try:
            print(rerender(Path(arg)))
        except (ValueError, OSError, KeyError) as exc:
            print(f"{arg}: cannot re-render: {exc}", file=sys.stderr)
            return 2
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
