"""The study scripts behind the docs' tables still run (tiny sizes; the numbers are not checked)."""

import importlib
import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))   # docs.studies.* by name, for the workers


def load(name):
    return importlib.import_module(f"docs.studies.{name}")


@pytest.mark.parametrize("name, argv, expect", [
    ("e1_students", ["--seeds", "1", "--nets", "1", "--settings", '[{"size": 40}]', "--learn-steps", "500",
                     "--demo-steps", "400", "--test-steps", "200"], "E1 collisions"),
    ("e3_students", ["--seeds", "1", "--drifts", "0,1", "--setting", '{"size": 40}', "--learn-steps", "500",
                     "--demo-steps", "400", "--teacher-steps", "300", "--test-steps", "200"],
     "total student, drift 1"),
    ("online_vs_batch", ["--seeds", "1,2", "--learn-steps", "500", "--demo-steps", "400", "--label-samples", "2",
                         "--tests", "1", "--test-steps", "200"], "paired difference from batch"),
    ("e1_aggregation", ["--seeds", "1", "--nets", "1", "--rounds", "1", "--round-steps", "300",
                        "--learn-steps", "500", "--demo-steps", "400", "--test-steps", "200"], "round 1:"),
    ("e3_why", ["--seeds", "1", "--nets", "1", "--learn-steps", "500", "--demo-steps", "400", "--label-samples", "2",
                "--test-steps", "300"], "| lab: teachers | 1 |"),
    ("teacher_spread", ["--teachers", "2", "--learn-steps-e1", "300", "--learn-steps-e3", "300", "--tests", "1",
                        "--test-steps", "200", "--scales", "1,2", "--teacher-param", "drift_std_deg=0.5"],
     "| E3 | 600 | {\"drift_std_deg\": 0.5} | 2 (0-1) |"),
    ("behaviours_nmse", ["--seeds", "1", "--behaviours", "follow-left:60", "--variants", "400:2", "--size", "30",
                         "--test-steps", "200", "--mean-samples", "2"], '"floor"'),
    ("behaviours_nmse", ["--seeds", "1", "--behaviours", "follow-left:60", "--spread", "200", "--streams", "2",
                         "--demo-steps", "400", "--size", "30"], '"cv"'),
])
def test_study_runs(name, argv, expect, tmp_path, capsys):
    load(name).main(argv + ["--cache", str(tmp_path), "--workers", "1"])
    assert expect in capsys.readouterr().out


def test_corner_diagnosis_runs(tmp_path, capsys):
    from app.experiments.prepare import teach_and_record

    made = teach_and_record("E1", learn_steps=500, demo_steps=400, seed=1, demo_seed=2, out_dir=str(tmp_path),
                            label_samples=2)
    load("student_collisions").main(["--teacher", made["teacher"], "--demo", made["demo"], "--setting", '{"size": 40}',
                            "--steps", "300", "--samples", "2", "--twins", "1", "--root", "7", "--index", "1"])
    from app.seeds import role_seed

    assert f"network 1, E1 test seed {role_seed(7, 'test E1', 1)}:" in capsys.readouterr().out



def test_reservoirpy_driving_runs(capsys):
    pytest.importorskip("reservoirpy")
    out = load("reservoirpy_driving").main(["--demo-steps", "400", "--size", "40", "--steps", "100", "--seeds", "1",
                                            "--worlds", "E1"])
    assert set(out) == {"float32 E1", "float64 E1"}
    assert "open-loop gap" in capsys.readouterr().out
