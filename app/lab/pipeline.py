"""The whole pipeline as one background job: INASY learns, its demonstration is recorded, a
RECNA readout is fitted on it, and RECNA drives.

Each stage is the lab's own command (``start_learning(steps=N)``, ``record``, ``fit``,
``drive_with``), so the result is the same as pressing the four buttons in order. The live
robot learns at full speed (the pace the user chose comes back afterwards); recording and
fitting run on their own workers while the view keeps running. The job's ``stage`` says
which stage runs and its progress goes 0..1 over the four. Cancelling it cancels the stage
that runs; a stage that fails (learning stopped by hand, a failed fit) fails the pipeline
with that stage's message.
"""

from __future__ import annotations

import math
import time
from app.lab.catalogue import LabError
from app.lab.jobs import Job
from app.lab.work import FitSpec

STAGES = ("learn", "record", "fit", "drive")
POLL = 0.05                 # seconds between looks at a running stage


def start(core: "app.lab.core.LabCore", *, learn_steps: int, record_steps: int, spec: FitSpec) -> Job:
    """Submit the pipeline job (refused while one runs, or with nonsense step counts)."""
    learn_steps, record_steps = int(learn_steps), int(record_steps)
    if learn_steps < 1:
        raise LabError(f"the pipeline's learning needs at least 1 step, got {learn_steps}")
    if record_steps < 2:
        raise LabError(f"a recording needs at least 2 steps, got {record_steps}")
    if core.store is None:
        raise LabError("this lab has no data folder to record into")
    if core.jobs.active("pipeline"):
        raise LabError("the pipeline is running already")
    return core.jobs.submit("pipeline", "run the whole pipeline",
                            lambda job: run(job, core, learn_steps, record_steps, spec))


def _stage(job: Job, index: int, fraction: float) -> None:
    job.stage = STAGES[index]
    job.set_progress((index + min(max(fraction, 0.0), 1.0)) / len(STAGES))


def _follow(job: Job, index: int, sub: Job) -> Job:
    """Wait for the sub-job ``sub``, mirroring its progress; cancel it if the pipeline is cancelled."""
    try:
        while not sub.wait(POLL):
            _stage(job, index, sub.progress)
    except BaseException:
        sub.cancel()
        sub.wait(10)
        raise
    if sub.status != "done":
        raise LabError(f"{STAGES[index]}: {sub.label}: {sub.status} {sub.message}".strip())
    return sub


def run(job: Job, core: "app.lab.core.LabCore", learn_steps: int, record_steps: int, spec: FitSpec) -> str:
    """The job's body; returns the name of the model that drives at the end."""
    _stage(job, 0, 0.0)
    pace = core.speed
    first, last = core.start_learning(steps=learn_steps).result(10)
    core.set_speed(math.inf).result(10)
    try:
        while core.learning:
            _stage(job, 0, (core.steps_learned - first) / (last - first))
            time.sleep(POLL)
    finally:
        if math.isfinite(pace):
            core.set_speed(pace).result(10)
        core.stop_learning().result(10)
    if core.steps_learned < last:
        raise LabError(f"learn: learning stopped after {core.steps_learned - first:,} of {learn_steps:,} steps")
    _stage(job, 1, 0.0)
    recording = _follow(job, 1, core.record(record_steps)).result
    _stage(job, 2, 0.0)
    model = _follow(job, 2, core.fit(recording.name, spec)).result
    _stage(job, 3, 0.0)
    core.drive_with(model.name).result(10)
    job.message = f"RECNA drives: {model.name} (training NMSE {model.esn.training_nmse:.4f})"
    _stage(job, 3, 1.0)
    return model.name
