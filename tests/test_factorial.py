"""recna study ablation --factors: the factorial's effect arithmetic, its cells' shared jobs, its CLI."""

from __future__ import annotations

import json

import pytest

from app.cli import main
from app.experiments.ablation import QUICK_ABLATION
from app.experiments.factorial import (cell_fields, cell_name, cells, coinciding_variant, effect_values, parse_factors,
                                       simple_effect_values, summarise_factorial)
from app.experiments.factorial_report import render

FACTORS = ("escape-side", "drift", "learner")


def synthetic(levels: tuple[int, ...], root: int) -> float:
    """A known model: 10 + a seed offset + 4 l0 - 6 l1 + 2 l2 + 8 l0 l1 - 2 l1 l2."""
    l0, l1, l2 = levels
    return 10.0 + 3.0 * root + 4 * l0 - 6 * l1 + 2 * l2 + 8 * l0 * l1 - 2 * l1 * l2


def test_main_effects_and_interactions_are_recovered_exactly():
    y = {c: synthetic(c, 0) for c in cells(FACTORS)}
    e = effect_values(y, 3)
    # main effect: the mean with the factor on minus off (over the others' cells); interaction: g / 2
    assert e == {"0": 4 + 8 / 2, "1": -6 + 8 / 2 - 2 / 2, "2": 2 - 2 / 2, "0x1": 8 / 2, "0x2": 0.0, "1x2": -2 / 2}
    simple = simple_effect_values(y, 3)
    assert simple[0, (1, 0)] == 4 + 8 and simple[0, (0, 1)] == 4 and simple[1, (1, 1)] == -6 + 8 - 2
    assert simple[2, (0, 1)] == 2 - 2 and simple[2, (1, 0)] == 2


def test_summary_bootstraps_the_per_seed_effects_and_judges_the_target():
    roots = [1, 2, 3, 4]
    grid = cells(FACTORS)
    per_seed = {}
    for r in roots:
        for c in grid:
            student = synthetic(c, r)
            per_seed[r, c] = {"E3 captures per 100k": student, "E3 collisions per 100k": 2.0 + c[0],
                              "E3 INASY captures per 100k": 10.0 + 3.0 * r, "E3 INASY collisions per 100k": 2.0 + r % 2}
    side = {c: "lab" if c[0] else "paper" for c in grid}
    table = summarise_factorial(QUICK_ABLATION, FACTORS, roots, per_seed, side)
    effects = {e["name"]: e["metrics"]["E3 captures per 100k"] for e in table["effects"]}
    # the seed offset cancels within a seed: every seed's effect is the model's, the interval a point
    assert effects["escape-side"]["values"] == [8.0] * 4 and effects["escape-side"]["low"] == effects["escape-side"]["high"] == 8.0
    assert effects["drift x learner"]["mean"] == -1.0 and effects["drift x learner"]["label"] == "< 0"
    assert effects["escape-side x learner"]["label"] == "includes 0" and effects["learner"]["label"] == "> 0"
    on_teacher = [e["name"] for e in table["effects"] if e["on_teacher"]]
    assert on_teacher == ["escape-side"]
    simple = {e["name"]: e["metrics"]["E3 captures per 100k"]["mean"] for e in table["simple_effects"]}
    assert simple["learner at escape-side on, drift on"] == 2 - 2
    # target: the students' captures are the teachers' (10 + 3 r) plus the model's terms; their collisions
    # (2 or 3) are at most 1.5 x the teachers' (2 or 3), so collisions hold and captures decide
    rows = {t["cell"]: t for t in table["target"]}
    assert rows["paper+escape-side"]["captures"]["verdict"] == "held"      # the teachers' + 4
    assert rows["paper+drift"]["captures"]["verdict"] == "not held"        # the teachers' - 6
    assert rows["paper+escape-side"]["collisions"]["tested"].endswith("(ratio of the means)")
    assert all(t["collisions"]["verdict"] == "held" for t in table["target"])
    met = table["target_met_by_paper_learner"]
    assert "paper+escape-side" in met and "paper+escape-side+drift" in met and "paper+drift" not in met
    assert "paper+escape-side+learner" not in met and rows["paper+escape-side+learner"]["met"]    # not the paper's learner
    text = render({**table, "seconds": 1.0, "jobs": 0, "command": None})
    assert "## Main effects and two-way interactions" in text and "half the difference" in text


def test_cells_are_the_ablation_variants_where_they_coincide():
    names = {cell_name(FACTORS, c): coinciding_variant(FACTORS, c) for c in cells(FACTORS)}
    assert names == {"paper": "paper", "paper+learner": None, "paper+drift": "paper+drift",
                     "paper+drift+learner": "lab-escape-side", "paper+escape-side": "paper+escape-side",
                     "paper+escape-side+learner": "lab-drift", "paper+escape-side+drift": None,
                     "paper+escape-side+drift+learner": "lab"}
    f = cell_fields(FACTORS, (0, 0, 1))
    assert f["labels"] == "mean" and f["input_scaling"] == 5.0 and f["extend_saturated"] and not f["drift"]
    with pytest.raises(ValueError, match="unknown factor 'nope'"):
        parse_factors("drift,nope")
    with pytest.raises(ValueError, match="repeats the change 'labels'"):
        parse_factors("learner,labels")


def _jobs(folder) -> set[str]:
    return {json.loads(p.read_text())["key"] for p in (folder / "runs" / "jobs").glob("*.json")}


def _is_e3(key: str) -> bool:
    fn, args, kwargs = json.loads(key)
    return args[0] == "E3" if fn == "drive_trial" else any(t["world"] == "E3" for t in kwargs["tests"])


def test_quick_factorial_runs_e3_only_and_shares_the_ablation_variants_jobs(tmp_path, capsys):
    out = tmp_path / "fac"
    assert main(["study", "ablation", "--quick", "--seeds", "1,2", "--out", str(out), "--factors",
                 ",".join(FACTORS), "--json"]) == 0
    summary = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    table = json.loads((out / "factorial.json").read_text())
    assert summary["cells"] == table["cells"] and len(table["cells"]) == 8
    assert (out / "factorial.md").read_text() == render(table) + "\n"
    assert not (out / "runs" / "seed_1" / "E1").exists()            # no E1 teacher for an E3 factorial
    first = _jobs(out)
    assert first and all(_is_e3(key) for key in first)
    assert table["jobs"] == 2 * (8 + 2)                              # per seed: 8 cells, 2 teachers' runs
    for row in table["cells"]:
        for name in ("E3 captures per 100k", "E3 INASY collisions per 100k", "E3 steps in loops (window 1000, fraction)"):
            assert len(row["metrics"][name]["values"]) == 2
    variants = "paper,lab,paper+escape-side,paper+drift,lab-drift,lab-escape-side"
    assert main(["study", "ablation", "--quick", "--seeds", "1", "--out", str(out), "--variants", variants,
                 "--no-timescales", "--json"]) == 0
    capsys.readouterr()
    new = _jobs(out) - first
    assert new and not any(_is_e3(key) for key in new)               # every E3 job of those variants was the factorial's
    ablation = {row["name"]: row for row in json.loads((out / "ablation.json").read_text())["variants"]}
    cellrows = {row["name"]: row for row in table["cells"]}
    assert ablation["lab-drift"]["metrics"]["E3 collisions per 100k"]["values"] == \
        cellrows["paper+escape-side+learner"]["metrics"]["E3 collisions per 100k"]["values"][:1]


@pytest.mark.parametrize("argv, message", [
    (["--factors", "drift,warp"], "--factors: unknown factor 'warp'"),
    (["--factors", "drift", "--variants", "paper"], "--variants does not apply with --factors"),
])
def test_bad_factorial_input_is_one_line_and_exit_2(tmp_path, capsys, argv, message):
    assert main(["study", "ablation", "--quick", "--seeds", "1", "--out", str(tmp_path / "x"), *argv]) == 2
    err = capsys.readouterr().err.strip()
    assert message in err and len(err.splitlines()) == 1
