"""The lab's live readout: it learns whoever drives, drives itself, and freezes into the catalogue."""

from __future__ import annotations

import math
import threading

import numpy as np
import pytest

from app.lab.core import INASY, REFLEX, LabCore, LabError
from app.lab.online import HISTORY_EVERY, LIVE
from reservoir import ESN
from tests.lab_helpers import running_lab, wait_for


@pytest.fixture
def core(tmp_path):
    lab = LabCore("E1", seed=0, data=tmp_path / "lab", speed=math.inf, playing=False).start()
    yield lab
    lab.stop()


def test_the_live_readout_learns_while_inasy_drives(core):
    assert core.snapshot().live is None and LIVE not in core.drivers()
    core.set_live_learning(True).result(60)
    core.step(1100).result(60)
    snap = core.snapshot()
    assert snap.driver == INASY and snap.live.learning and LIVE in snap.drivers
    assert snap.live.learned_steps == 1000                   # after the reservoir's washout of 100
    assert snap.live.history[:, 0].tolist() == list(range(HISTORY_EVERY, 1001, HISTORY_EVERY))
    assert math.isfinite(snap.live.rolling_nmse) and snap.live.size == 400
    core.set_live_learning(False).result(60)
    core.step(300).result(60)
    assert core.snapshot().live.learned_steps == 1000 and not core.snapshot().live.learning


def test_the_live_readout_learns_from_the_shadow_when_another_controller_drives(core):
    core.drive_with(REFLEX).result(10)
    core.set_live_learning(True).result(60)
    core.step(600).result(60)
    snap = core.snapshot()
    assert snap.driver == REFLEX and snap.live.learned_steps == 500
    labels = snap.plot_shadow[-100:]
    assert np.isfinite(labels).all()                          # INASY's view of the reflexes' inputs


def test_recna_live_drives_and_keeps_learning_in_its_own_states(core):
    core.set_live_learning(True).result(60)
    core.step(2000).result(120)
    core.drive_with(LIVE).result(10)
    before = core.snapshot().live.learned_steps
    core.step(800).result(120)
    snap = core.snapshot()
    assert snap.driver == LIVE and snap.live.learning
    assert snap.live.learned_steps == before + 700           # a driver swap restarts its state: a washout
    assert np.isfinite(snap.plot_shadow[-50:]).all()         # INASY labels as the shadow
    assert snap.units is not None and np.abs(snap.plot_units[:, -50:]).max() > 0
    assert (np.abs(snap.plot_turn[-200:]) <= 15.0).all()
    core.set_live_learning(False).result(60)
    core.step(200).result(60)
    assert core.snapshot().live.learned_steps == before + 700 and core.snapshot().driver == LIVE


def test_freezing_puts_an_ordinary_model_in_the_catalogue_and_learning_goes_on(core, tmp_path):
    with pytest.raises(LabError, match="no live readout"):
        core.freeze_live()
    core.set_live_learning(True).result(60)
    with pytest.raises(LabError, match="learned nothing"):
        core.freeze_live()
    core.step(1600).result(120)
    name = core.freeze_live()
    assert name == "RECNA1-live-1k" and name in core.models and name in core.drivers()
    frozen = core.models[name].esn
    weights = frozen.W_out.copy()
    saved = ESN.load(tmp_path / "lab" / "models" / f"{name}.npz")
    np.testing.assert_array_equal(saved.W_out, weights)
    assert saved.training["readout"] == "rls" and saved.training["training_steps"] == 1500
    assert core.freeze_live("mine") == "mine"
    core.step(300).result(60)
    np.testing.assert_array_equal(frozen.W_out, weights)    # the catalogue's copy does not learn on
    core.drive_with(name).result(10)
    core.step(300).result(60)
    assert core.snapshot().driver == name


def test_switching_from_other_threads_never_tears_the_readout(core):
    """Commands from several threads while the lab runs at full speed: every step either learns
    or not, the readout stays finite, and learned steps only grow."""
    core.set_live_learning(True).result(60)
    core.play().result(10)
    wait_for(lambda: core.snapshot().live.learned_steps > 200, timeout=60, what="learning")
    errors: list[BaseException] = []
    seen: list[int] = []

    def toggle(k: int) -> None:
        try:
            for i in range(15):
                core.set_live_learning(bool((i + k) % 2)).result(10)
                core.drive_with((LIVE, INASY, REFLEX)[(i + k) % 3]).result(10)
                seen.append(core.snapshot().live.learned_steps)
        except BaseException as exc:   # noqa: BLE001 - reported below
            errors.append(exc)

    threads = [threading.Thread(target=toggle, args=(k,)) for k in range(3)]
    for t in threads:
        t.start()
    for t in threads:
        t.join(60)
    core.set_live_learning(True).result(60)
    core.pause().result(10)
    assert not errors
    student = core.live_student
    assert np.isfinite(student.student.learner.readout.W_out).all()
    assert student.student.learner.readout.is_positive_definite()
    assert core.snapshot().live.learned_steps >= max(seen)


def test_the_panel_switches_learning_drives_and_freezes(tmp_path):
    pytest.importorskip("viser")
    with running_lab(tmp_path) as (core, _server, dash):
        dash.live.learn.value = True
        wait_for(lambda: core.snapshot().live is not None and core.snapshot().live.learned_steps > 300,
                 timeout=60, what="live learning")
        dash.frame()
        assert "steps learned" in dash.live.state.content
        wait_for(lambda: (dash.frame(), len(dash.live.curve.data[0]) > 2)[1], timeout=30, what="the NMSE curve")
        dash.live.drive.value = True
        wait_for(lambda: core.driver_name == LIVE, what="RECNA (live) driving")
        dash.live.name.value = "from-panel"
        dash.live.freeze.value = True
        wait_for(lambda: "from-panel" in core.models, what="the frozen model")
        dash.live.learn.value = False
        wait_for(lambda: not core.snapshot().live.learning, what="learning off")
