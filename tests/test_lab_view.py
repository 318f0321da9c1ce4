"""What the lab shows and the newcomer's path: true-length rays with reading marks, camera
framing, the Start here pipeline, the place-field view, the editor's respawn and description
controls with one undo step per committed field, and the catalogue's atomic names."""

from __future__ import annotations

import math
import threading

import numpy as np
import pytest

viser = pytest.importorskip("viser")

from app.lab.camera import camera_for  # noqa: E402
from app.lab.catalogue import Catalogue  # noqa: E402
from app.lab.core import FitSpec, LabCore  # noqa: E402
from app.lab.store import LabStore  # noqa: E402
from tests.lab_helpers import running_lab, wait_for  # noqa: E402

SMALL = FitSpec(preset="custom", size=40, pools=((1.0, 1.0),), ridge=1e-4, washout=20, seed=1)


@pytest.fixture
def lab(tmp_path):
    with running_lab(tmp_path) as (core, server, dash):
        yield core, server, dash


def _hit_distances(core, snap):
    """The noise-free distance from the body's surface to what each ray hits, at the snapshot's pose."""
    from sim import SimState

    x, y, heading = snap.pose
    state = SimState(x=x, y=y, heading=heading, t=0, present=snap.present, respawn_at=(-1,) * len(snap.present))
    return core.sim.cast(state)[0]


def test_no_drawn_ray_ends_beyond_the_true_hit(lab):
    core, _server, dash = lab
    r = core.params.radius
    longer = 0
    for _ in range(30):
        wait_for(lambda: core.total > 0, what="steps")
        core.pause().result(5)
        dash.frame()
        snap = dash.snapshot()
        hit = np.minimum(_hit_distances(core, snap), core.params.sensor_range)
        x, y, _ = snap.pose
        seg = dash.robot.drawn_rays().astype(float)               # world coordinates
        drawn = np.hypot(seg[:, 1, 0] - x, seg[:, 1, 1] - y) - r
        assert np.allclose(np.hypot(seg[:, 0, 0] - x, seg[:, 0, 1] - y), r, atol=1e-2)   # from the body's surface
        assert (drawn <= hit + 1e-2).all(), (drawn - hit).max()
        assert np.allclose(drawn, hit, atol=1e-2)                 # and they reach it
        ticks = dash.robot.drawn_ticks().astype(float)
        centres = ticks.mean(axis=1)
        assert np.allclose(np.hypot(centres[:, 0] - x, centres[:, 1] - y) - r, snap.ray_reading, atol=1e-2)
        longer += int((snap.ray_reading > hit + 1).sum())
        core.play().result(5)
        core.step(7).result(5)
    assert longer > 0, "with noise of SD 60 some readings lie past the hit: the dots show it, the rays do not"


def test_readings_only_hides_the_rays(lab):
    core, _server, dash = lab
    dash.frame()
    n_all = len(dash.robot.handle.points)
    dash.run.readings_only.value = True
    dash.frame()
    assert len(dash.robot.drawn_rays()) == 0 and len(dash.robot.handle.points) == n_all - 17
    assert len(dash.robot.drawn_ticks()) == 17
    dash.run.readings_only.value = False
    dash.frame()
    assert len(dash.robot.drawn_rays()) == 17


def test_the_camera_frames_the_arena_on_a_world_switch(lab):
    core, server, dash = lab
    for key in ("E3", "E2"):
        dash.worlds.pick.value = key
        dash.worlds.switch.value = True
        wait_for(lambda: core.sim.world.name == key, what=f"the switch to {key}")
        dash.frame()
        want, look_at, _ = camera_for(core.sim.world.bounds)
        assert np.allclose(server.initial_camera.position, want) and np.allclose(server.initial_camera.look_at, look_at)
        assert dash.worlds.pick.value == key


def test_camera_fills_the_canvas_along_the_limiting_side():
    bounds = (0, 0, 1600, 500)
    for width, height in ((1000, 900), (1400, 300)):
        position, _, fov = camera_for(bounds, width, height)
        shown_h = 2 * position[2] * math.tan(fov / 2)
        shown_w = shown_h * width / height
        assert shown_w >= 1600 and shown_h >= 500
        assert min(shown_w / 1600, shown_h / 500) < 1.05        # one side nearly touches the edge


def test_the_whole_pipeline_ends_with_recna_driving(lab):
    core, _server, dash = lab
    dash.start_here.learn_steps.value = 1500
    dash.start_here.record_steps.value = 400
    job = core.run_pipeline(learn_steps=1500, record_steps=400, spec=SMALL)
    with pytest.raises(Exception, match="running already"):
        core.run_pipeline(learn_steps=10, record_steps=10)
    assert job.wait(120) and job.status == "done", job.message
    assert core.driver_name in core.models and job.result == core.driver_name
    assert core.steps_learned >= 1500 and not core.learning and core.recordings
    assert math.isinf(core.speed)                      # the lab's pace is given back (it was full speed)
    dash.frame()
    text = dash.start_here.steps.content
    assert "RECNA drives" in text and "Whole pipeline**: **done**" in text and "1,500 steps" in text


def test_start_here_buttons_one_by_one(lab):
    core, _server, dash = lab
    start = dash.start_here
    start.learn_steps.value = 1200
    start.learn.value = True
    wait_for(lambda: core.steps_learned >= 1200 and not core.learning, timeout=60, what="1200 steps learned")
    start.record_steps.value = 300
    start.record.value = True
    wait_for(lambda: core.recordings, timeout=60, what="a recording")
    wait_for(lambda: not core.jobs.active(), what="the recording to end")
    start.fit.value = True
    wait_for(lambda: core.models, timeout=120, what="a fitted readout")
    start.drive.value = True
    wait_for(lambda: core.driver_name in core.models, what="RECNA driving")
    assert core.speed == 30.0
    dash.frame()
    assert start.steps.content.count("**done**") == 4


def test_place_field_of_a_unit_and_of_the_turn(lab):
    core, _server, dash = lab
    job = core.record(400)
    assert job.wait(30) and job.status == "done"
    fit = core.fit(job.result.name, SMALL)
    assert fit.wait(60) and fit.status == "done"
    place = dash.place
    place.show.value = "the readout's turn"
    t0 = core.total
    wait_for(lambda: core.total > t0 + 500, what="steps")
    view = core.place_field()
    assert view.source == "turn" and view.samples > 400 and np.isfinite(view.mean).sum() > 3
    assert np.nanmax(np.abs(view.mean)) <= core.params.max_turn_deg
    place.draw()
    assert place.view.handle is not None and "turn" in place.legend.content
    place.show.value = "a reservoir unit"
    place.unit.value = 3
    assert core.place_field().samples == 0 or core.place_field().source == 3
    wait_for(lambda: core.place_field().source == 3, what="unit 3")
    t0 = core.total
    wait_for(lambda: core.total > t0 + 300, what="steps")
    assert core.place_field().samples == 0              # INASY drives: no reservoir, nothing gathered
    core.drive_with(fit.result.name).result(5)
    wait_for(lambda: core.place_field().samples > 300, what="samples of unit 3")
    view = core.place_field()
    assert view.gathering and np.nanmax(np.abs(view.mean)) <= 1.0
    place.draw()
    n = int(np.isfinite(view.mean).sum())
    assert len(place.view.handle.points) >= n and "unit 3" in place.legend.content
    with pytest.raises(Exception, match="not in this reservoir"):
        core.show_place_field(40).result(5)
    place.show.value = "off"
    place.draw()
    assert core.place_field() is None and place.view.handle is None


def test_typing_is_one_undo_step_and_respawn_and_description_are_editable(lab):
    core, _server, dash = lab
    panel = dash.editor
    panel.enter_button.value = True
    undo_before = panel.editor.undo_label
    for typed in ("m", "my", "my w", "my world"):                 # keystrokes
        panel.name.value = typed
    assert panel.editor.world.name == "E1-edited" and panel.pending == {"name": "my world"}
    panel.description.value = "A corridor"
    panel.description.value = "A corridor with three blocks"
    panel.respawn.value = "after a delay"                          # a choice commits at once, with the typing
    world = panel.editor.world
    assert world.name == "my world" and world.description == "A corridor with three blocks"
    assert world.respawn == (3000, 4000)
    panel.delay_low.value = 200
    panel.delay_high.value = 500
    panel.tools.value = "Target"
    panel.click_at(300, 250)
    assert panel.editor.world.respawn == (200, 500)
    labels = []
    while panel.editor.can_undo and panel.editor.undo_label != undo_before:
        labels.append(panel.editor.undo_label)
        panel.undo.value = True
    assert labels == ["add target", "set respawn", "set respawn", "set description", "rename"]
    assert panel.editor.world.name == "E1-edited" and panel.name.value == "E1-edited"
    for _ in labels:
        panel.redo.value = True
    panel.leave_button.value = True
    wait_for(lambda: core.sim.world.name == "my world", what="the edited world")
    assert core.sim.world.respawn == (200, 500) and core.sim.world.description.startswith("A corridor")


def test_catalogue_names_are_reserved_atomically(tmp_path):
    catalogue = Catalogue(LabStore(tmp_path / "lab"))
    names, barrier = [], threading.Barrier(8)

    def grab():
        barrier.wait()
        names.append(catalogue.reserve("models", "RECNA1-demo"))

    threads = [threading.Thread(target=grab) for _ in range(8)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert len(set(names)) == 8 and "RECNA1-demo" in names
    with pytest.raises(ValueError, match="exists already"):
        catalogue.reserve("models", "RECNA1-demo", exact=True)


def test_core_lists_nothing_half_made_when_a_fit_fails(tmp_path):
    core = LabCore("E1", seed=0, data=tmp_path / "lab", speed=math.inf).start()
    try:
        job = core.record(300)
        assert job.wait(30) and job.status == "done"
        bad = core.fit(job.result.name, FitSpec(preset="custom", size=40, pools=((0.5, 1.0),), seed=1))
        assert bad.wait(60) and bad.status == "failed" and bad.message
        assert core.models == {} and core.catalogue.problems() == []
    finally:
        core.stop()
