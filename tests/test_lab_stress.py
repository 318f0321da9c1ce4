"""A stress test: five tabs' worth of clicks on the lab's controls, in a random order, for 30 s,
while recordings, fits and the whole pipeline run.

Each "tab" is a thread that triggers the dashboard's controls the way viser's callback pool
does (``handle.value = ...`` runs the callback in the calling thread). Afterwards the lab is
alive, every command's Future is resolved, every job has ended, the catalogue is consistent
(every entry's file exists and loads), nothing but refusals of bad requests (ValueError and
its kin) reached the callbacks' guard, and no thread died of an exception.
"""

from __future__ import annotations

import math
import random
import threading
import time

import pytest

viser = pytest.importorskip("viser")

from tests.lab_helpers import lab_threads, running_lab, wait_for  # noqa: E402

SECONDS = 30.0
TABS = 5


def _actions(dash):
    """(name, action) pairs: what a person can press or change in the lab."""
    start, run, drive, place, teacher = dash.start_here, dash.run, dash.drive, dash.place, dash.teacher
    record, fit, worlds, editor = dash.record, dash.fit, dash.worlds, dash.editor

    def press(handle):
        return lambda rng: setattr(handle, "value", True)

    def choose(handle, options):
        return lambda rng: setattr(handle, "value", rng.choice(list(options)))

    return [
        ("start: learn", press(start.learn)), ("start: record", press(start.record)),
        ("start: fit", press(start.fit)), ("start: drive", press(start.drive)),
        ("start: pipeline", press(start.pipeline)),
        ("run: play/pause", press(run.play)), ("run: step", press(run.step)), ("run: reset", press(run.reset)),
        ("run: frame", press(run.frame)), ("run: speed", choose(run.speed, run.speed.options)),
        ("run: readings only", lambda rng: setattr(run.readings_only, "value", rng.random() < 0.5)),
        ("run: trail", lambda rng: setattr(run.trail, "value", rng.choice([10, 500, 2000, 20000]))),
        ("drive: INASY", press(drive.inasy)), ("drive: RECNA", press(drive.recna)),
        ("drive: reflex", press(drive.reflex)),
        ("drive: readout", lambda rng: setattr(drive.readout, "value", rng.choice(list(drive.readout.options)))),
        ("drive: drift", lambda rng: setattr(drive.drift, "value", rng.choice([0.0, 1.0, 20.0]))),
        ("place: show", choose(place.show, place.show.options)),
        ("place: unit", lambda rng: setattr(place.unit, "value", rng.choice([0, 3, 39, 5000]))),
        ("place: clear", press(place.clear)),
        ("teacher: learn", press(teacher.learn)), ("teacher: stop", press(teacher.stop_learning)),
        ("teacher: save", press(teacher.save)), ("teacher: load", press(teacher.load)),
        ("record: record", press(record.record)),
        ("fit: fit", press(fit.fit)),
        ("fit: train on", lambda rng: setattr(fit.train_on, "value", rng.choice(list(fit.train_on.options)))),
        ("worlds: pick", choose(worlds.pick, ["E1", "E2", "E3", "E4"])), ("worlds: switch", press(worlds.switch)),
        ("editor: enter", press(editor.enter_button)), ("editor: leave", press(editor.discard)),
        ("editor: use", press(editor.leave_button)),
        ("editor: click", lambda rng: editor.click_at(rng.uniform(0, 1600), rng.uniform(0, 500))
         if editor.active else None),
        ("editor: tool", lambda rng: setattr(editor.tools, "value", rng.choice(list(editor.tools.options)))),
        ("editor: name", lambda rng: setattr(editor.name, "value", rng.choice(["a", "ab", "stress world"]))),
        ("editor: undo", press(editor.undo)),
    ]


def test_five_tabs_clicking_at_random_for_30_seconds(tmp_path):
    died: list[str] = []
    old_hook = threading.excepthook
    threading.excepthook = lambda args: died.append(f"{args.thread.name}: {args.exc_type.__name__}: {args.exc_value}")
    try:
        with running_lab(tmp_path, start_dashboard=True) as (core, _server, dash):
            futures = []
            real_call = core.runner.call

            def call(fn):
                fut = real_call(fn)
                futures.append(fut)
                return fut

            core.runner.call = call
            # small work, so that many jobs start and end within the 30 s
            dash.start_here.learn_steps.value = 500
            dash.start_here.record_steps.value = 300
            dash.record.steps.value = 300
            dash.record.label_samples.value = 2
            dash.fit.preset.value = "custom"
            dash.fit.size.value = 40
            first = core.record(400)
            assert first.wait(30) and first.status == "done"
            dash.frame()
            actions = _actions(dash)
            counts: dict[str, int] = {}
            deadline = time.monotonic() + SECONDS

            def tab(seed: int) -> None:
                rng = random.Random(seed)
                while time.monotonic() < deadline:
                    name, act = rng.choice(actions)
                    try:
                        act(rng)
                    except ValueError:          # a refusal raised directly (a click_at outside the editor)
                        pass
                    counts[name] = counts.get(name, 0) + 1
                    time.sleep(rng.uniform(0.0, 0.05))

            tabs = [threading.Thread(target=tab, args=(i,), name=f"stress-tab-{i}") for i in range(TABS)]
            for t in tabs:
                t.start()
            fits_seen = 0
            while any(t.is_alive() for t in tabs):
                fits_seen = max(fits_seen, len(core.jobs.active("fit")))
                time.sleep(0.1)
            assert sum(counts.values()) > 200 and len(counts) == len(actions), counts
            if dash.editor.active:
                dash.editor.discard.value = True
            # a tab may have left the lab paused or at a slow pace, which the pipeline's learning honours
            core.play().result(10)
            core.set_speed(math.inf).result(10)
            for job in core.jobs.jobs():
                assert job.wait(120), f"{job.label} still running"
            wait_for(lambda: all(f.done() for f in futures), timeout=30, what="every future resolved")
            assert fits_seen >= 1, "fits ran while the tabs clicked"
            # alive: it steps, the view draws, the catalogue is sound
            total = core.total
            wait_for(lambda: core.total > total + 10, what="the lab stepping")
            dash.frame()
            assert core.catalogue.problems() == []
            assert core.models and core.recordings
            unexpected = [e for e in dash.refusals if not isinstance(e, ValueError)]
            assert unexpected == [], unexpected
        assert died == []
    finally:
        threading.excepthook = old_hook
    assert lab_threads() == []
