"""The committed study outputs agree with each other, with ``docs/results.md`` and with the README.

``docs/ablation``, ``docs/factorial`` and ``docs/reproduce`` are one run each: their reports must be what their
JSON renders to, and the result tables of ``docs/results.md`` and the README's headline must be
what those JSON files render to (``app.experiments.readme_tables``), so a rerun that changes a
number fails here until the pages are rewritten from it.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from app.experiments import readme_tables
from app.experiments.ablation_report import render as render_ablation
from app.experiments.side_by_side import render as render_side_by_side

ROOT = Path(__file__).resolve().parents[1]
PLACED = [(page, name) for page, names in readme_tables.PAGES.items() for name in names]


@pytest.mark.parametrize("source", [readme_tables.ABLATION, readme_tables.ABLATION_CHANGES], ids=["ablation", "changes"])
def test_ablation_report_is_what_its_json_renders_to(source):
    table = json.loads(source.read_text())
    assert (source.parent / "ablation.md").read_text() == render_ablation(table) + "\n"


def test_factorial_report_is_what_its_json_renders_to():
    from app.experiments.factorial_report import render as render_factorial

    folder = ROOT / "docs" / "factorial"
    table = json.loads((folder / "factorial.json").read_text())
    assert (folder / "factorial.md").read_text() == render_factorial(table) + "\n"


def test_reproduce_report_is_what_its_json_renders_to():
    combined = json.loads(readme_tables.REPRODUCE.read_text())
    assert (ROOT / "docs" / "reproduce" / "report.md").read_text() == render_side_by_side(combined) + "\n"


@pytest.mark.parametrize("page,name", PLACED, ids=[f"{p.name}:{n}" for p, n in PLACED])
def test_results_table_is_rendered_from_the_committed_run(page, name):
    text = page.read_text()
    found = readme_tables.blocks(text)
    assert name in found, f"{page.name} has no <!-- table: {name} --> block"
    assert text.count(f"<!-- table: {name} -->") == 1
    assert found[name] == readme_tables.render(name), (
        f"{page.name}'s {name} table differs from the committed run: python -m app.experiments.readme_tables")


def test_every_table_has_one_page_and_pages_hold_no_other_tables():
    assert sorted(name for _, name in PLACED) == sorted(readme_tables.TABLES)
    for page, names in readme_tables.PAGES.items():
        assert sorted(readme_tables.blocks(page.read_text())) == sorted(names), page.name


def test_rewrite_replaces_only_the_blocks(tmp_path):
    text = "intro\n<!-- table: ablation-changes -->\nold\n<!-- /table -->\nafter\n"
    new = readme_tables.rewrite(text)
    assert new.startswith("intro\n<!-- table: ablation-changes -->\n| change | seeds |") and new.endswith("<!-- /table -->\nafter\n")
    assert readme_tables.rewrite(new) == new
    with pytest.raises(KeyError, match="unknown results table 'nope'"):
        readme_tables.rewrite("<!-- table: nope -->\nx\n<!-- /table -->\n")
    path = tmp_path / "R.md"
    path.write_text(text)
    assert readme_tables.main([str(path)]) == 0 and path.read_text() == new


def test_results_page_states_each_methods_verdict_counts_as_the_run_does():
    from app.experiments.side_by_side import verdict_counts

    methods = json.loads(readme_tables.REPRODUCE.read_text())["methods"]
    for method in ("paper", "lab"):
        claims = methods[method]["claims"]
        assert all({"claim", "measured", "verdict", "tested", "value", "interval", "bar", "held"} <= set(c) for c in claims)
        assert all(c["held"] == (c["verdict"] == "held") for c in claims)
    rendered = readme_tables.render("reproduce-claims")
    assert f"| claims | | {verdict_counts(methods['paper']['claims'])} | {verdict_counts(methods['lab']['claims'])} |" in rendered


def test_no_committed_verdict_is_a_ratio_against_a_denominator_of_zero():
    """Every committed claim's ratio bar stands on a denominator whose interval excludes 0; the
    others are judged on the difference (bar 0)."""
    methods = json.loads(readme_tables.REPRODUCE.read_text())["methods"]
    seeds = json.loads((ROOT / "docs" / "seeds" / "seeds.json").read_text())
    over = json.loads(readme_tables.SEEDS.read_text())["methods"]
    every = [c for r in methods.values() for c in r["claims"]] + [c for s in seeds.values() for m in s.values() for c in m]
    every += [c for m in over.values() for c in m] + json.loads(readme_tables.ABLATION.read_text())["verdicts"]
    for c in every:
        assert c["verdict"] in ("held", "not held", "unresolved")
        if "ratio" in c["tested"]:
            assert c["bar"] > 0 and c["interval"] is not None and np.isfinite(c["value"])
        assert c["interval"] is not None or c["p"] is not None or c.get("parts") or c["verdict"] == "unresolved"


def test_online_page_table_is_the_studys_rendering_of_its_committed_rows():
    import importlib.util

    spec = importlib.util.spec_from_file_location("online_vs_batch", ROOT / "docs" / "studies" / "online_vs_batch.py")
    study = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(study)
    rows = [json.loads(line) for line in (ROOT / "docs" / "studies" / "online_vs_batch.jsonl").read_text().splitlines()]
    assert [row["root"] for row in rows] == [1, 2, 3, 4, 5, 6]
    assert study.table(rows, 10_000) in (ROOT / "docs" / "online.md").read_text()


def test_seeds_report_is_what_its_seeds_runs_render_to():
    from app.experiments.plan import Plan
    from app.experiments.seeds import seeds_report

    folder = ROOT / "docs" / "seeds"
    order = [int(s) for s in json.loads((folder / "seeds.json").read_text())]
    runs = {s: json.loads((folder / f"seed_{s}" / "results.json").read_text()) for s in order}
    for s, run in runs.items():      # seeds.json holds each run's claims
        assert {m: r["claims"] for m, r in run["methods"].items()} == json.loads((folder / "seeds.json").read_text())[str(s)]
    plan = Plan.from_dict(runs[order[0]]["methods"]["paper"]["plan"])
    assert (folder / "seeds.md").read_text().rstrip("\n") == seeds_report(runs, plan)


def test_the_ablation_and_the_seeds_runs_share_their_first_networks_results():
    """The same root seed gives the same teachers, networks and test streams to both commands, so
    the ablation's per-seed E2 mean is the mean of the seeds run's first networks, exactly."""
    ablation = json.loads(readme_tables.ABLATION.read_text())
    n = ablation["plan"]["networks"]
    rows = {row["name"]: row for row in ablation["variants"]}
    for method in ("paper", "lab"):
        metric = rows[method]["metrics"]["E2 collisions per 10k"]
        for root, value in zip(rows[method]["root_seeds"], metric["values"]):
            run = json.loads((ROOT / "docs" / "seeds" / f"seed_{root}" / method / "results.json").read_text())
            first = run["table3"]["RECNA1"]["e2_collisions"]["values"][:n]
            assert sum(first) / n * 10_000 / ablation["plan"]["short_test_steps"] == value, (method, root)
