"""Trials: plain functions of plain arguments (paths, names, numbers) returning plain dicts.

They run in worker processes (a local pool or Dask), so each loads what it needs from files
and returns only JSON-friendly values and small arrays.
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np

from app.loop.compare import TeacherShadow
from app.controllers.fitting import LAB_FIT
from app.controllers.registry import load_controller
from app.loop.chunked import run_chunked
from app.loop.diagnosis import RunDiagnosis
from app.seeds import run_generators, run_stream
from reservoir import ESN, ESNConfig
from sim import RobotParams, Simulator
from worlds import load_world


def model_config(spec: dict[str, Any], input_dim: int = 34) -> ESNConfig:
    """An ESNConfig from ``{"config": "RECNA1", "size": ..., "pools": ..., ...}``."""
    spec = dict(spec)
    preset = spec.pop("config", None)
    overrides = {k: v for k, v in spec.items() if k in ESNConfig.__dataclass_fields__}
    if "pools" in overrides:
        overrides["pools"] = tuple(tuple(p) for p in overrides["pools"])
    if preset:
        return ESNConfig.preset(preset, input_dim=input_dim, **overrides)
    return ESNConfig(input_dim=input_dim, **overrides)


def fit_model(demo_path: str, spec: dict[str, Any], *, seed: int, index: int,
              out_path: str | None = None) -> dict[str, Any]:
    """Fit one reservoir (``spec`` plus ``seed``/``index``) on a demonstration's inputs -> turn
    (``spec["labels"]``: ``"commanded"``, the default, or ``"mean"``, see ``app.recording.demo``).

    ``spec["memoryless"]``: fit the readout on the 34 inputs alone, or with ``spec["delays"]`` = k on
    the last k inputs (the delay line, ``app.controllers.memoryless``; seed and index are then
    unused). ``spec["config"]`` "FEATURES-ONLY" is RECNA1's reservoir with W = 0 and leak 1
    (``reservoir.config``). Returns ``nmse``, eq. (5) in-sample: against the targets fitted, on the
    training run's noisy states after the washout (what the paper reports). With
    ``spec["heldout_demo"]`` (a second demonstration by the same teacher) also ``nmse_heldout``:
    the controller's output (noise-free, from x = 0, clipped to the actuator's 15 degrees) against
    that demonstration's recorded commands after the washout (what every method can be compared
    on); ``nmse_heldout_targets``: the readout's unclipped output against the second
    demonstration's own targets of the kind fitted (the same labels and extension; the paper's
    method: its commands, the lab's: its noise-averaged, extended labels); and
    ``nmse_train_commands``: the clipped output on the training demonstration against its commands.
    """
    from app.recording.demo import load_demo
    from app.controllers.recna import training_targets

    demo = load_demo(demo_path)
    targets = training_targets(demo, labels=spec.get("labels", "commanded"), extend_to=spec.get("extend_saturated"),
                               extend_from=spec.get("extend_from"))
    washout, ridge = int(spec.get("washout", LAB_FIT.washout)), float(spec.get("ridge", LAB_FIT.ridge))
    started = time.perf_counter()
    if spec.get("memoryless"):
        from app.controllers.memoryless import fit_linear, save_linear

        model, nmse = fit_linear(demo.inputs, targets, washout=washout, ridge=ridge, delays=int(spec.get("delays", 1)))
        if out_path:
            save_linear(model, out_path, training={"washout": washout, "ridge": ridge, "labels": spec.get("labels")})
    else:
        model = ESN(model_config(spec, demo.inputs.shape[1]), seed=seed, index=index)
        nmse = model.fit(demo.inputs, targets, washout=washout, ridge=ridge,
                         state_noise=float(spec.get("state_noise", LAB_FIT.state_noise)))
        if out_path:
            model.save(out_path)
    seconds = time.perf_counter() - started
    out = {"nmse": float(nmse), "fit_seconds": seconds, "path": out_path, "index": index}
    if spec.get("heldout_demo"):
        second = load_demo(spec["heldout_demo"])
        out["nmse_heldout"] = _command_nmse(model, second, washout)
        out["nmse_train_commands"] = _command_nmse(model, demo, washout)
        out["nmse_heldout_targets"] = _target_nmse(model, second, spec, washout)
    return out


def _target_nmse(model, demo, spec: dict[str, Any], washout: int) -> float | None:
    """The readout (unclipped, noise-free) against ``demo``'s targets of the kind ``spec`` fits;
    None where ``demo`` lacks them (noise-averaged labels not recorded)."""
    from app.controllers.recna import training_targets
    from app.recording.demo import DemoFileError
    from reservoir.metrics import nmse

    try:
        targets = training_targets(demo, labels=spec.get("labels", "commanded"), extend_to=spec.get("extend_saturated"),
                                   extend_from=spec.get("extend_from"))
    except DemoFileError:
        return None
    turns = np.asarray(model.predict(demo.inputs), dtype=np.float64)
    return float(nmse(np.asarray(targets, dtype=np.float64)[washout:], turns[washout:]))


def _command_nmse(model, demo, washout: int, max_turn: float = 15.0) -> float:
    from reservoir.metrics import nmse

    turns = np.clip(np.asarray(model.predict(demo.inputs), dtype=np.float64), -max_turn, max_turn)
    return float(nmse(demo.labels("commanded")[washout:], turns[washout:]))


def drive_trial(world: str, controller: str, *, steps: int, seed: int, record: bool = False,
                    teacher_for_comparison: str | None = None, probe_units: int = 0,
                    drift_std: float = 0.0, decode_target: bool = False, diagnose: bool = False,
                    robot: dict[str, Any] | None = None) -> dict[str, Any]:
    """Run a frozen controller (``"reflex"``, a teacher file or a model file) in ``world``.

    Returns the run summary; with ``record`` also ``poses`` and ``turns``; with
    ``teacher_for_comparison`` the NMSE of this controller's turn against what that teacher
    would command on the same inputs, and both roughnesses; with ``probe_units`` the
    activations of that many randomly chosen reservoir units; with ``decode_target`` (a
    reservoir controller) the held-out accuracy of a linear "target in view" decoder from its
    states and from its inputs (``app.experiments.decoder``); with ``diagnose`` also ``diagnosis``,
    the measures that say why (``app.loop.diagnosis``: time with a target in view, sightings
    captured, collisions after captures, steps in loops). Generators: the run's simulator and
    controller streams (``run_generators(seed)``), the shadow teacher's and the probe's choice its
    ``"shadow"`` and ``"probe"`` streams (``app.loop.episode.RUN_STREAMS``). ``robot``: overrides of
    ``RobotParams``' defaults (``RobotParams.from_overrides``), echoed in the result when given.
    """
    sim = Simulator(load_world(world), RobotParams.from_overrides(robot))
    sim_rng, ctrl_rng = run_generators(seed)
    ctrl = load_controller(controller, rng=ctrl_rng)
    if drift_std > 0:
        if not hasattr(ctrl, "drift_std_deg"):
            raise ValueError(f"{controller}: this controller has no exploration drift to set")
        ctrl.drift_std_deg = drift_std
    shadow = None
    if teacher_for_comparison:
        shadow = TeacherShadow(load_controller(teacher_for_comparison, rng=run_stream(seed, "shadow")), steps)
    units = traces = decoder = None
    probed = None   # the units run_chunked records: the probe's, or all of them for the decoder
    if probe_units and hasattr(ctrl, "esn"):
        units = np.sort(run_stream(seed, "probe").choice(ctrl.esn.size, probe_units, replace=False))
        traces = np.empty((steps, len(units)), dtype=np.float32)
        probed = units
    if decode_target and getattr(getattr(ctrl, "esn", None), "size", 0):
        from app.experiments.decoder import TargetInView

        decoder = TargetInView(ctrl, steps)
        probed = np.arange(ctrl.esn.size)

    def keep(c) -> None:
        if traces is not None:
            traces[c.start:c.start + len(c)] = c.units if decoder is None else c.units[:, units]
        if decoder is not None:
            decoder.add_chunk(c, c.units)

    why = RunDiagnosis(steps, 2 * sim.params.radius, sim.world.bounds[:2]) if diagnose else None
    watchers = ([keep] if probed is not None else []) + ([why] if why is not None else [])
    result = run_chunked(sim, ctrl, steps, sim_rng, shadow=shadow, probe_units=probed,
                         chunk_watchers=watchers, record=record or shadow is not None)
    out: dict[str, Any] = {"world": world, "controller": controller, "seed": seed, "drift_std": drift_std,
                           **result.summary(),
                           "capture_steps": result.capture_steps, "respawn_steps": result.respawn_steps,
                           "collision_steps": result.collision_steps, **({"robot": dict(robot)} if robot else {})}
    if record:
        out["poses"] = result.poses.astype(np.float32)
        out["turns"] = result.turns.astype(np.float32)
    if shadow is not None:
        out.update(shadow.report(result.turns))
    if units is not None:
        out["units"] = units.tolist()
        out["unit_traces"] = traces[:result.steps]
    if decoder is not None:
        out["target_decoder"] = decoder.report()
    if why is not None:
        out["diagnosis"] = why.report(result.capture_steps, result.collision_steps)
    return out


def fit_and_test(demo_path: str, spec: dict[str, Any], *, seed: int, index: int,
                 tests: list[dict[str, Any]], out_path: str | None = None) -> dict[str, Any]:
    """Fit one network and run each test ``{"world", "steps", "seed", ...}`` with it (a test's
    ``"robot"``: :func:`drive_trial`'s overrides of the robot's parameters)."""
    import tempfile
    import os

    with tempfile.TemporaryDirectory() as tmp:
        path = out_path or os.path.join(tmp, "model.npz")
        fitted = fit_model(demo_path, spec, seed=seed, index=index, out_path=path)
        results = [drive_trial(t["world"], path, steps=int(t["steps"]), seed=int(t["seed"]),
                                   record=bool(t.get("record", False)),
                                   teacher_for_comparison=t.get("teacher"),
                                   probe_units=int(t.get("probe_units", 0)),
                                   drift_std=float(t.get("drift_std", 0.0)),
                                   decode_target=bool(t.get("decode_target", False)),
                                   diagnose=bool(t.get("diagnose", False)), robot=t.get("robot"))
                   for t in tests]
    label = f"{spec.get('config', 'custom')} network {index} (seed {seed})"
    for test, result in zip(tests, results):
        result["controller"] = out_path or label
        result["label"] = test.get("label", test["world"])
    fitted["tests"] = results
    if not out_path:
        fitted["path"] = None
    return fitted

