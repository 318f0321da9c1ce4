"""``recna study behaviours --quick``: the whole pipeline at a tiny size."""

from __future__ import annotations

import json

import pytest

from app.experiments.behaviours_study import QUICK, StudyPlan, role_seed
from app.experiments.switching import settled_after
from app.cli import main


@pytest.fixture(scope="module")
def quick(tmp_path_factory):
    out = tmp_path_factory.mktemp("study")
    assert main(["study", "behaviours", "--quick", "--out", str(out), "--workers", "2", "--json"]) == 0
    return out


def test_quick_study_writes_its_report_and_measures_every_readout(quick, capsys):
    names = list(QUICK.behaviours[:QUICK.max_behaviours])
    study = json.loads((quick / "behaviours.json").read_text())
    assert study["behaviours"] == names
    rows = study["rows"]
    k = len(names)
    per_seed_size = 2 * (k * (k + 1) // 2 + 2 * k)        # shared subsets, separate, solo; two worlds each
    runs = sum(len(QUICK.seeds_of(size)) for size in QUICK.sizes)
    assert len(rows) == per_seed_size * runs + 2 * k * len(QUICK.seeds)     # + the supervisors
    for row in rows:
        assert row["steps"] == QUICK.test_steps and 0 <= row["collisions_per_10k"]
        assert row["setting"] in ("trained", "unseen")
        shadowed = row["setting"] == "trained" and (row["readout"] in ("solo", "supervisor") or row["k"] == k)
        assert (row["nmse_vs_supervisor"] >= 0 and row["nmse_vs_supervisor_single"] >= 0) if shadowed else \
            row["nmse_vs_supervisor"] is None
    assert {r["world"] for r in rows if r["behaviour"] == "seek"} == {"E3", "E4"}
    assert {r["world"] for r in rows if r["behaviour"] == "explore"} == {"E1", "E2"}
    follow = [r for r in rows if r["behaviour"] == "follow-left:60"]
    assert follow and all("wall_held" in r and r["task"] == r["wall_held"] for r in follow)
    seek = [r for r in rows if r["behaviour"] == "seek"]
    assert all(r["task"] == r["captures_per_10k"] for r in seek)
    assert set(study["capacity"]["trained"]) == {str(s) for s in QUICK.sizes}
    focus = [p for p in study["curves"] if p["size"] == QUICK.focus_size and p["setting"] == "trained"]
    assert [p["k"] for p in focus] == list(range(1, k + 1)) and all(p["seeds"] == list(QUICK.seeds) for p in focus)
    assert all(p["verdict"] in ("holds", "fails", "unresolved") for p in study["curves"])
    assert {f["behaviour"] for f in study["floor"]} == set(names)
    switches = study["switches"]
    assert len(switches) == k * (k - 1) and all(s["size"] == QUICK.switch_size for s in switches)
    assert all("wall_steps" in s for s in switches if s["to"].startswith("follow-"))
    assert all("capture_steps" in s for s in switches if s["to"] == "seek")
    text = (quick / "behaviours.md").read_text()
    assert "## Capacity" in text and "## Switching" in text and "## The floor" in text
    assert (quick / "behaviours.png").stat().st_size > 10_000


def test_a_second_run_into_the_same_folder_runs_no_new_job(quick, capsys):
    first = json.loads((quick / "behaviours.json").read_text())
    assert first["new_jobs"] > 0
    capsys.readouterr()
    assert main(["study", "behaviours", "--quick", "--out", str(quick), "--workers", "1", "--json"]) == 0
    printed = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    again = json.loads((quick / "behaviours.json").read_text())
    assert printed["new_jobs"] == 0 and again["new_jobs"] == 0
    assert again["rows"] == first["rows"] and again["curves"] == first["curves"]
    assert len(again["launches"]) == 2 and again["launches"][1]["new_jobs"] == 0


@pytest.mark.parametrize("argv, message", [(["--sizes", "a,b"], "--sizes: expected comma-separated integers"),
                                           (["--max-behaviours", "99"], "--max-behaviours must be in 1..7"),
                                           (["--seeds", "1,1"], "--seeds: values repeat"),
                                           (["--focus-size", "123"], "--focus-size 123 is not one of the sizes"),
                                           (["--test-steps", "5"], "--test-steps must be an integer >= 100"),
                                           (["--hold-ratio", "0"], "--hold-ratio must be in (0, 10)"),
                                           (["--other-seeds", "-1"], "--other-seeds must be an integer >= 0")])
def test_bad_arguments_exit_2_with_one_line(tmp_path, capsys, argv, message):
    assert main(["study", "behaviours", "--quick", "--out", str(tmp_path), *argv]) == 2
    err = capsys.readouterr().err
    assert message in err and err.count("\n") == 1


def test_the_study_group_lists_its_studies(capsys):
    with pytest.raises(SystemExit) as done:
        main(["study", "--help"])
    assert done.value.code == 0 and "behaviours" in capsys.readouterr().out


def test_roles_are_named_children_of_the_root_seed():
    assert role_seed(1, "test", "explore") == role_seed(1, "test", "explore")
    assert len({role_seed(1, "test", "explore"), role_seed(1, "test", "seek"), role_seed(1, "record", "explore"),
                role_seed(2, "test", "explore")}) == 4
    with pytest.raises(ValueError):
        StudyPlan(behaviours=("explore", "explore"))


def test_settled_after_finds_the_first_long_enough_run():
    assert settled_after([False, True, True, False, True, True, True], 3) == 4
    assert settled_after([True, True], 3) is None
