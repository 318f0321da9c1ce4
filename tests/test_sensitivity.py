"""recna study sensitivity: the robot's and the reservoir's unstated choices reach the runs."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from app.cli import main
from app.experiments.overrides import reservoir_fields
from app.experiments.prepare import teach_and_record
from app.experiments.sensitivity import SensitivityPlan, flips
from app.experiments.trials import drive_trial
from app.recording.demo import load_demo
from reservoir import ESN, ESNConfig
from sim import RobotParams, Simulator
from teacher import load_teacher
from worlds import load_world


def _moves(poses: np.ndarray) -> np.ndarray:
    return np.hypot(np.diff(poses[:, 0].astype(float)), np.diff(poses[:, 1].astype(float)))


def test_the_speed_reaches_the_experiments_simulator():
    slow = drive_trial("E1", "reflex", steps=300, seed=3, record=True, robot={"speed": 3.0})
    default = drive_trial("E1", "reflex", steps=300, seed=3, record=True)
    moved = _moves(slow["poses"])
    assert np.all((np.abs(moved - 3.0) < 1e-3) | (moved < 1e-6)) and np.sum(moved > 1) > 100
    assert np.all(np.abs(_moves(default["poses"])[_moves(default["poses"]) > 1] - 6.0) < 1e-3)
    assert slow["robot"] == {"speed": 3.0} and "robot" not in default      # echoed only when set


def test_a_teacher_and_its_demonstrations_are_made_with_the_robot_given(tmp_path):
    made = teach_and_record("E1", learn_steps=200, demo_steps=100, seed=1, demo_seed=2, out_dir=str(tmp_path),
                            robot={"speed": 3.0, "noise_std": 0.0}, second_demo_seed=4)
    for demo in (made["demo"], made["second_demo"]):
        meta = load_demo(demo).meta["robot"]
        assert meta["speed"] == 3.0 and meta["noise_std"] == 0.0 and meta["noise_on_miss"] is False
    assert load_teacher(made["teacher"], rng=np.random.default_rng(0)).meta["robot"]["speed"] == 3.0
    with pytest.raises(ValueError, match="unknown robot parameter 'sped'"):
        RobotParams.from_overrides({"sped": 3.0})


def _ranges(sim: Simulator, state) -> tuple[np.ndarray, np.ndarray]:
    distance, kind = sim.cast(state)
    return distance, kind


def test_noise_sd_0_reads_exact_distances_and_missed_rays_take_noise_only_when_asked():
    world = load_world("E1")
    exact = Simulator(world, RobotParams.from_overrides({"noise_std": 0.0}))
    state = exact.initial_state()
    missed = None
    for heading in range(0, 360, 15):     # a pose with some ray that hits nothing within range
        state = type(state)(x=state.x, y=state.y, heading=float(heading) - 180, t=0, present=state.present,
                            respawn_at=state.respawn_at)
        distance, kind = exact.cast(state)
        if np.any(kind == 0) and np.any(kind != 0):
            missed = np.flatnonzero(kind == 0)
            break
    assert missed is not None
    hit = kind != 0
    obs = exact.sense(state, np.random.default_rng(1))
    assert np.array_equal(obs.distance[hit], np.clip(distance[hit] / 300.0, 0, 1)) and np.all(obs.distance[~hit] == 1)
    off = Simulator(world, RobotParams())
    on = Simulator(world, RobotParams.from_overrides({"noise_on_miss": True}))
    rng_off, rng_on = np.random.default_rng(5), np.random.default_rng(5)
    reads_off = np.array([off.sense(state, rng_off).distance[missed] for _ in range(20)])
    reads_on = np.array([on.sense(state, rng_on).distance[missed] for _ in range(20)])
    assert np.all(reads_off == 1.0)
    assert np.sum(reads_on < 1.0) > 5           # the noise pulls a missed ray below "nothing detected"


def _jacobian_radius(esn: ESN) -> float:
    J = np.diag(1 - esn.leak) + esn.leak[:, None] * esn.W
    return float(np.max(np.abs(np.linalg.eigvals(J))))


def test_the_spectral_radius_on_the_leaky_jacobian():
    on_j = ESN(ESNConfig.preset("RECNA2", input_dim=34, size=80, radius_of="jacobian", spectral_radius=0.95), seed=4)
    on_w = ESN(ESNConfig.preset("RECNA2", input_dim=34, size=80), seed=4)
    assert math.isclose(_jacobian_radius(on_j), 0.95, rel_tol=1e-9)
    assert _jacobian_radius(on_w) > 0.95 and math.isclose(float(np.max(np.abs(np.linalg.eigvals(on_w.W)))), 0.9)
    assert np.allclose(on_j.W / np.abs(on_j.W).max(), on_w.W / np.abs(on_w.W).max())    # the same W, scaled
    floor = ESN(ESNConfig.preset("RECNA2", input_dim=34, size=80, radius_of="jacobian"), seed=4)
    assert not floor.W.any() and math.isclose(_jacobian_radius(floor), 0.9)        # the leak floor: W = 0
    one = ESN(ESNConfig.preset("RECNA1", input_dim=34, size=80, radius_of="jacobian"), seed=4)
    assert np.array_equal(one.W, ESN(ESNConfig.preset("RECNA1", input_dim=34, size=80), seed=4).W)   # leak 1: J = W
    with pytest.raises(ValueError, match="below its leak floor"):
        ESNConfig.preset("RECNA3", input_dim=34, radius_of="jacobian", spectral_radius=0.8)
    assert reservoir_fields("RECNA1", (("radius_of", "jacobian"), ("bias_scaling", 0.2))) == {"bias_scaling": 0.2}
    assert reservoir_fields("FEATURES-ONLY", (("spectral_radius", 0.95), ("bias_scaling", 0.2))) == {"bias_scaling": 0.2}


def test_the_plan_lists_each_unstated_choice_once_against_the_default():
    names = [s.name for s in SensitivityPlan().settings()]
    assert names == ["default", "noise SD 0", "noise SD 7.75", "noise SD 30", "noise SD 120", "noise on missed rays",
                     "speed 3", "speed 12", "bias 0.2", "radius 0.9 on the Jacobian"]
    assert SensitivityPlan(jacobian_radii=(0.95,)).settings()[-1].reservoir == (("radius_of", "jacobian"),
                                                                               ("spectral_radius", 0.95))
    results = [{"setting": {"name": n}, "verdicts": [{"method": "paper", "claim": "c", "verdict": v, "value": 1.0,
                                                      "interval": [0, 2]}]}
               for n, v in (("default", "held"), ("a", "held"), ("b", "unresolved"))]
    assert [(f["setting"], f["default"], f["now"]) for f in flips(results)] == [("b", "held", "unresolved")]


def test_study_sensitivity_quick_end_to_end_and_resumable(tmp_path, capsys):
    out = tmp_path / "sens"
    argv = ["study", "sensitivity", "--quick", "--seeds", "1,2", "--sweeps", "speed,radius", "--speeds", "3,6",
            "--out", str(out), "--workers", "2", "--json"]
    assert main(argv) == 0
    table = json.loads((out / "sensitivity.json").read_text())
    assert json.loads(capsys.readouterr().out.strip().splitlines()[-1])["flips"] == table["flips"]
    assert [r["setting"]["name"] for r in table["results"]] == ["default", "speed 3", "radius 0.9 on the Jacobian"]
    for r in table["results"]:
        claims = {(e["method"], e["claim"]) for e in r["verdicts"]}
        assert ("paper", "E2 collisions: RECNA3 < RECNA2 < RECNA1 (both paired differences)") in claims
        assert {("lab", "E3: RECNA1's captures at least 0.5 x INASY's"),
                ("paper", "E2: RECNA1's collisions at most 1.5 x INASY's")} <= claims
        assert all(e["verdict"] in ("held", "not held", "unresolved") for e in r["verdicts"])
    speed = json.loads((out / "settings" / "speed_3" / "ablation.json").read_text())
    assert speed["plan"]["robot"] == [["speed", 3.0]] and table["plan"]["speeds"] == [3.0, 6.0]
    keys = [json.loads(p.read_text())["key"] for p in (out / "runs" / "jobs").glob("*.json")]
    assert any('"robot": {"speed": 3.0}' in k for k in keys) and any('"robot"' not in k for k in keys)
    teachers = [json.loads(p.read_text())["key"] for p in (out / "runs" / "teachers").glob("*.json")]
    assert len(teachers) == 2 * 3 * 2           # default and speed 3 (the radius reuses the default's teachers)
    # the radius on the Jacobian leaves RECNA1 as it is: the same jobs, the same E3 captures
    rows = {r["setting"]["name"]: r["variants"] for r in table["results"]}
    assert rows["radius 0.9 on the Jacobian"]["paper"]["E3 captures per 100k"] == rows["default"]["paper"]["E3 captures per 100k"]
    text = (out / "sensitivity.md").read_text()
    assert "## Which verdicts flip" in text and "| speed 3 |" in text
    assert main(argv) == 0 and json.loads(capsys.readouterr().out.strip().splitlines()[-1])["results"][1]["new_jobs"] == 0


@pytest.mark.parametrize("extra, needle", [
    (["--noise-sds", "0,abc"], "--noise-sds: expected numbers"),
    (["--noise-sds", "-1"], "--noise-sds: noise_std must be a finite number >= 0"),
    (["--speeds", "3,20"], "--speeds: speed (20.0) must be below the radius"),
    (["--bias", "0"], "--bias: bias must be > 0"),
    (["--jacobian-radii", "0.5"], "--jacobian-radii: a radius on the Jacobian must be >= 0.9"),
    (["--sweeps", "noise,colour"], "--sweeps: unknown sweep 'colour'"),
    (["--networks", "0"], "--networks"),
])
def test_study_sensitivity_bad_input_exits_2_naming_the_flag(extra, needle, capsys, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    try:
        rc = main(["study", "sensitivity", "--seeds", "1", "--out", "o", *extra])
    except SystemExit as exc:
        rc = exc.code
    err = capsys.readouterr().err.strip()
    assert rc == 2 and len(err.splitlines()) == 1 and needle in err
    assert not (tmp_path / "o").exists()


def test_the_committed_sweep_is_what_its_json_renders_to():
    from pathlib import Path

    from app.experiments.sensitivity_report import render

    folder = Path(__file__).resolve().parents[1] / "docs" / "sensitivity"
    table = json.loads((folder / "sensitivity.json").read_text())
    assert (folder / "sensitivity.md").read_text() == render(table) + "\n"
    assert table["flips"] == flips(table["results"])
    from app.experiments.ablation_report import render as render_ablation

    for r in table["results"]:          # each setting's own ablation table, committed beside it
        setting = json.loads((folder / r["folder"] / "ablation.json").read_text())
        assert (folder / r["folder"] / "ablation.md").read_text() == render_ablation(setting) + "\n"
        assert setting["plan"]["robot"] == [list(p) for p in r["setting"]["robot"]]
