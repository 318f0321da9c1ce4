"""Trials: plain functions of plain arguments (paths, names, numbers) returning plain dicts.

They run in worker processes (a local pool or Dask), so each loads what it needs from files
and returns only JSON-friendly values and small arrays.
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np

from app.compare import TeacherShadow
from app.controllers import load_controller
from app.episode import run_episode, run_generators
from reservoir import ESN, ESNConfig
from sim import Simulator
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
    (``spec["labels"]``: ``"commanded"``, the default, or ``"mean"``, see ``app.demo``)."""
    from app.demo import load_demo
    from app.recna import training_targets

    demo = load_demo(demo_path)
    esn = ESN(model_config(spec, demo.inputs.shape[1]), seed=seed, index=index)
    targets = training_targets(demo, labels=spec.get("labels", "commanded"), extend_to=spec.get("extend_saturated"),
                               extend_from=spec.get("extend_from"))
    started = time.perf_counter()
    nmse = esn.fit(demo.inputs, targets, washout=int(spec.get("washout", 100)),
                   ridge=float(spec.get("ridge", 1e-6)), state_noise=float(spec.get("state_noise", 1e-6)))
    seconds = time.perf_counter() - started
    if out_path:
        esn.save(out_path)
    return {"nmse": float(nmse), "fit_seconds": seconds, "path": out_path, "index": index}


def drive_trial(world: str, controller: str, *, steps: int, seed: int, record: bool = False,
                    teacher_for_comparison: str | None = None, probe_units: int = 0,
                    drift_std: float = 0.0) -> dict[str, Any]:
    """Run a frozen controller (``"reflex"``, a teacher file or a model file) in ``world``.

    Returns the run summary; with ``record`` also ``poses`` and ``turns``; with
    ``teacher_for_comparison`` the NMSE of this controller's turn against what that teacher
    would command on the same inputs, and both roughnesses; with ``probe_units`` the
    activations of that many randomly chosen reservoir units.
    """
    sim = Simulator(load_world(world))
    sim_rng, ctrl_rng = run_generators(seed)
    ctrl = load_controller(controller, rng=ctrl_rng)
    if drift_std > 0:
        if not hasattr(ctrl, "drift_std_deg"):
            raise ValueError(f"{controller}: this controller has no exploration drift to set")
        ctrl.drift_std_deg = drift_std
    watchers = []
    shadow = None
    if teacher_for_comparison:
        shadow = TeacherShadow(load_controller(teacher_for_comparison, rng=np.random.default_rng(seed + 1)), steps)
        watchers.append(shadow)
    probe = None
    if probe_units and hasattr(ctrl, "esn"):
        units = np.sort(np.random.default_rng(seed).choice(ctrl.esn.size, probe_units, replace=False))
        probe = _UnitProbe(ctrl, units, steps)
        watchers.append(probe)
    result = run_episode(sim, ctrl, steps, sim_rng, watchers=watchers,
                         record=record or shadow is not None)
    out: dict[str, Any] = {"world": world, "controller": controller, "seed": seed, "drift_std": drift_std,
                           **result.summary(),
                           "capture_steps": result.capture_steps, "respawn_steps": result.respawn_steps,
                           "collision_steps": result.collision_steps}
    if record:
        out["poses"] = result.poses.astype(np.float32)
        out["turns"] = result.turns.astype(np.float32)
    if shadow is not None:
        out.update(shadow.report(result.turns))
    if probe is not None:
        out["units"] = probe.units.tolist()
        out["unit_traces"] = probe.traces[:result.steps]
    return out


def fit_and_test(demo_path: str, spec: dict[str, Any], *, seed: int, index: int,
                 tests: list[dict[str, Any]], out_path: str | None = None) -> dict[str, Any]:
    """Fit one network and run each test ``{"world", "steps", "seed", ...}`` with it."""
    import tempfile
    import os

    with tempfile.TemporaryDirectory() as tmp:
        path = out_path or os.path.join(tmp, "model.npz")
        fitted = fit_model(demo_path, spec, seed=seed, index=index, out_path=path)
        results = [drive_trial(t["world"], path, steps=int(t["steps"]), seed=int(t["seed"]),
                                   record=bool(t.get("record", False)),
                                   teacher_for_comparison=t.get("teacher"),
                                   probe_units=int(t.get("probe_units", 0)),
                                   drift_std=float(t.get("drift_std", 0.0)))
                   for t in tests]
    label = f"{spec.get('config', 'custom')} network {index} (seed {seed})"
    for test, result in zip(tests, results):
        result["controller"] = out_path or label
        result["label"] = test.get("label", test["world"])
    fitted["tests"] = results
    if not out_path:
        fitted["path"] = None
    return fitted


class _UnitProbe:
    def __init__(self, controller, units: np.ndarray, steps: int):
        self.controller = controller
        self.units = units
        self.traces = np.empty((steps, len(units)), dtype=np.float32)

    def __call__(self, t, state, observation, turn, events, new_state) -> None:
        self.traces[t] = self.controller.reservoir_state[self.units]
