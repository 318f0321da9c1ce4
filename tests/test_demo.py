"""Demonstration files: keys, dtypes, shapes, validation, chunked writes that survive a kill."""

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from app.demo import DEMO_KEYS, DemoFileError, load_demo, record_demo
from app.episode import run_generators
from sim import RobotParams, Simulator
from teacher import Inasy, reflex_only, save_teacher
from worlds import load_world

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def e1():
    return Simulator(load_world("E1"), RobotParams())


def test_demo_has_documented_keys_dtypes_shapes(e1, tmp_path):
    sim_rng, ctrl_rng = run_generators(3)
    seen = []
    path = record_demo(e1, reflex_only(ctrl_rng), 1200, sim_rng, tmp_path / "d.npz", chunk=500,
                       meta_extra={"seed": 3}, progress=seen.append)
    with np.load(path, allow_pickle=False) as data:
        assert set(data.files) == set(DEMO_KEYS) | {"meta"}
    demo = load_demo(path)
    assert demo.inputs.shape == (1200, 34) and demo.inputs.dtype == np.float32
    assert demo.turn.shape == (1200,) and demo.turn.dtype == np.float32
    assert demo.pose.shape == (1200, 3)
    assert demo.collision.dtype == bool and demo.capture.dtype == bool
    assert demo.complete and demo.steps == 1200 and demo.meta["steps"] == 1200
    m = demo.meta
    assert m["format"] == "recna-demo" and m["format_version"] == 1 and m["world"] == "E1"
    assert len(m["world_sha256"]) == 64 and m["seed"] == 3 and m["robot"]["n_sensors"] == 17
    assert np.all((demo.distances >= 0) & (demo.distances <= 1))
    assert set(np.unique(demo.colours)) <= {-1.0, 0.0, 1.0}
    assert np.abs(demo.turn).max() <= 15.0
    assert demo.collision.sum() > 0          # the reflex baseline does collide
    assert seen[-1] == 1200
    # the first pose is the start pose: inputs[t] was sensed at pose[t]
    np.testing.assert_allclose(demo.pose[0], load_world("E1").start_pose)


def test_demo_replays_the_teacher_exactly(e1, tmp_path):
    """Feeding the recorded inputs back to an identical teacher reproduces the turns."""
    sim_rng, ctrl_rng = run_generators(4)
    path = record_demo(e1, reflex_only(ctrl_rng), 800, sim_rng, tmp_path / "d.npz")
    demo = load_demo(path)
    sim_rng, ctrl_rng = run_generators(4)
    from app.episode import run_episode
    r = run_episode(e1, reflex_only(ctrl_rng), 800, sim_rng, record=True)
    np.testing.assert_array_equal(demo.turn, r.turns.astype(np.float32))


def test_record_refuses_a_learning_teacher(e1, tmp_path):
    with pytest.raises(ValueError):
        record_demo(e1, Inasy(rng=np.random.default_rng(0)), 10, np.random.default_rng(0), tmp_path / "d.npz")


def test_should_stop_gives_a_complete_shorter_file(e1, tmp_path):
    calls = []
    path = record_demo(e1, reflex_only(np.random.default_rng(0)), 5000, np.random.default_rng(1),
                       tmp_path / "d.npz", chunk=1000, should_stop=lambda: len(calls.append(0) or calls) >= 2)
    demo = load_demo(path)
    assert demo.steps == 2000 and demo.complete


@pytest.mark.parametrize("damage", ["truncate", "garbage", "missing_key", "dtype", "foreign", "steps"])
def test_bad_demo_files(e1, tmp_path, damage):
    path = record_demo(e1, reflex_only(np.random.default_rng(0)), 300, np.random.default_rng(1), tmp_path / "d.npz")
    with np.load(path, allow_pickle=False) as data:
        arrays = {k: data[k] for k in data.files}
    if damage == "truncate":
        path.write_bytes(path.read_bytes()[: path.stat().st_size // 2])
    elif damage == "garbage":
        path.write_bytes(b"\x00" * 100)
    else:
        if damage == "missing_key":
            del arrays["capture"]
        elif damage == "dtype":
            arrays["inputs"] = arrays["inputs"].astype(np.float64)
        elif damage == "foreign":
            arrays["meta"] = np.array('{"format": "recna-teacher", "format_version": 1}')
        elif damage == "steps":
            arrays["turn"] = arrays["turn"][:-1]
        np.savez(path, **arrays)
    with pytest.raises(DemoFileError) as err:
        load_demo(path)
    assert "\n" not in str(err.value) and str(path) in str(err.value)


def test_killed_recording_keeps_whole_chunks(tmp_path):
    """A real ``python -m app record`` killed by SIGKILL after its first flush leaves a valid file."""
    sim_rng, ctrl_rng = run_generators(0)
    teacher_path = save_teacher(reflex_only(ctrl_rng), tmp_path / "t.npz", seed=0, world_name="E1")
    out = tmp_path / "demo.npz"
    chunk = 2000
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    proc = subprocess.Popen([sys.executable, "-m", "app", "record", "--world", "E1", "--teacher", str(teacher_path),
                             "--steps", "200000", "--seed", "1", "--out", str(out), "--chunk", str(chunk)],
                            cwd=ROOT, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    try:
        deadline = time.monotonic() + 30
        while not out.exists():
            assert proc.poll() is None, proc.stderr.read().decode()
            assert time.monotonic() < deadline, "no chunk flushed within 30 s"
            time.sleep(0.02)
        time.sleep(0.1)
        proc.send_signal(signal.SIGKILL)
        proc.wait(10)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    demo = load_demo(out)
    assert demo.steps >= chunk and demo.steps % chunk == 0 and demo.steps < 200000
    assert not demo.complete and demo.meta["requested_steps"] == 200000
    assert demo.inputs.shape == (demo.steps, 34)
