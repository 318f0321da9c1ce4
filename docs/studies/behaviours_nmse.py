"""Why a solo student's closed-loop NMSE against its supervisor stays near 1 (docs/behaviours.md).

Per root seed (``--seeds``) and behaviour (``--behaviours``) the study's demonstration is made as
``recna study behaviours`` makes it (``behaviours_study.demonstrate``: the same roles), under
each variant of ``--variants`` (``demo_steps:label_samples[:input_scaling]``); a solo reservoir of ``--size``
units (the study's network role) is fitted on it and drives one ``--test-steps`` closed-loop test
in the behaviour's world, shadowed by its supervisor. Per run it prints and writes to ``--out``:

- ``train``: the readout's NMSE on its own demonstration (open loop, the teacher's path);
- ``single``: the driven turn against the supervisor's command on the one noisy sensing the
  student acted on (what the study reported as ``nmse_vs_supervisor``);
- ``mean``: against the supervisor's mean command over ``--mean-samples`` fresh sensings of the
  same state, on the student's own path (``TeacherShadow`` with a ``MeanCommand``);
- ``floor``: the ``single`` NMSE that a student producing the supervisor's mean command exactly
  would still get on that path (the label noise of one sensing);
- ``turn_sd``, ``shadow_sd``, ``mean_sd``: the SD of the driven turn, of the single-sensing
  command and of the mean command (degrees);
- ``task``: the behaviour's task measure.

With ``--spread N1,N2,...`` it measures instead each solo student's run-to-run spread: its task
measure on ``--streams`` test streams (role ``behaviours spread``) at each test length, with the
SD and the coefficient of variation over the streams (the full plan's demonstration).

    .venv/bin/python docs/studies/behaviours_nmse.py --seeds 1,2 --variants 10000:4,10000:16,30000:16
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[2]))
from app.experiments.executors import exit_with_parent  # noqa: E402
from docs.studies.common import one_blas_thread  # noqa: E402


def _solo(root: int, name: str, plan, folder: Path, size: int):
    """The study's demonstration of ``name`` under ``plan`` (into ``folder``) and a solo reservoir of
    ``size`` units fitted on it as the study fits: (its files, the behaviour, the network, its training NMSE)."""
    import numpy as np

    from app.behaviours import parse_behaviour
    from app.controllers.recna import training_targets
    from app.experiments import behaviours_study as bs
    from app.recording.demo import load_demo
    from reservoir import ESN, ESNConfig

    made = bs.demonstrate(str(folder), name, root, plan.to_dict())
    demo = load_demo(made["demo"])
    b = parse_behaviour(name)
    targets = training_targets(demo, labels="mean", **({"extend_to": plan.extend_saturated,
                                                        "extend_from": plan.extend_from}
                                                       if b.extends_hard_turns else {}))
    esn = ESN(ESNConfig(input_dim=34, size=size, input_scaling=plan.input_scaling),
              seed=bs.role_seed(root, "network", size, "solo"))
    statistics = esn.statistics(demo.inputs, targets, washout=plan.washout, noise_rng=np.random.default_rng(
        bs.role_seed(root, "harvest", size, "solo", name)))
    return made, b, esn, float(esn.fit_statistics(statistics, ridge=plan.ridge))


def run_one(job: tuple) -> dict:
    """One (root, behaviour, variant): demonstrate, fit solo, drive once with both shadows."""
    root, name, demo_steps, label_samples, scaling, a = job
    from dataclasses import replace

    import numpy as np

    from app.behaviours import supervisor
    from app.behaviours.measures import WallProbe, task_measures
    from app.controllers.recna import RecnaController
    from app.experiments import behaviours_study as bs
    from app.loop.chunked import run_chunked
    from app.loop.compare import MeanCommand, TeacherShadow
    from app.seeds import run_generators
    from reservoir import nmse
    from sim import Simulator
    from worlds import load_world

    plan = replace(bs.FULL, demo_steps=demo_steps, label_samples=label_samples, behaviours=(name,),
                   max_behaviours=1, input_scaling=scaling or bs.FULL.input_scaling,
                   learn_e1_steps=a.learn_steps or bs.FULL.learn_e1_steps,
                   learn_e3_steps=a.learn_steps or bs.FULL.learn_e3_steps)
    made, b, esn, train = _solo(root, name, plan, a.cache / f"d{demo_steps}_k{label_samples}_s{scaling:g}", a.size)
    sim = Simulator(load_world(b.world))
    sim_rng, ctrl_rng = run_generators(bs.role_seed(root, "test", name))
    controller = RecnaController(esn, drift_std_deg=plan.student_drift_deg, rng=ctrl_rng)
    shadow_rng = np.random.default_rng(bs.role_seed(root, "shadow", name))
    shadowing = supervisor(b, rng=shadow_rng, teacher=made["teacher"])
    mean = MeanCommand(shadowing, sim, a.mean_samples, np.random.default_rng(bs.role_seed(root, "labels", name)))
    shadow = TeacherShadow(shadowing, a.test_steps, mean=mean)
    probe = WallProbe(sim, b.side, a.test_steps) if b.follows else None
    result = run_chunked(sim, controller, a.test_steps, sim_rng, record=True, shadow=shadow,
                         watchers=[probe] if probe is not None else ())
    report = shadow.report(result.turns)
    n = len(result.turns)
    return {"root": root, "behaviour": name, "demo_steps": demo_steps, "label_samples": label_samples,
            "input_scaling": plan.input_scaling,
            "train": train, "single": report["nmse_vs_teacher"], "mean": report["nmse_vs_teacher_mean"],
            "floor": float(nmse(shadow.turns[:n], shadow.means[:n])),
            "turn_sd": float(np.std(result.turns)), "shadow_sd": float(np.std(shadow.turns[:n])),
            "mean_sd": float(np.std(shadow.means[:n])),
            "task": task_measures(result, b, probe)["task"]}


def spread_one(job: tuple) -> dict:
    """One (root, behaviour): the solo student's task measure on ``--streams`` test streams per length."""
    root, name, lengths, a = job
    from dataclasses import replace

    import numpy as np

    from app.behaviours.measures import WallProbe, task_measures
    from app.controllers.recna import RecnaController
    from app.experiments import behaviours_study as bs
    from app.loop.chunked import run_chunked
    from app.seeds import run_generators
    from sim import Simulator
    from worlds import load_world

    plan = replace(bs.FULL, behaviours=(name,), max_behaviours=1, demo_steps=a.demo_steps,
                   learn_e1_steps=a.learn_steps or bs.FULL.learn_e1_steps,
                   learn_e3_steps=a.learn_steps or bs.FULL.learn_e3_steps)
    _, b, esn, _ = _solo(root, name, plan, a.cache / f"spread_d{plan.demo_steps}_k{plan.label_samples}", a.size)
    rows = []
    for length in lengths:
        tasks = []
        for k in range(a.streams):
            sim = Simulator(load_world(b.world))
            sim_rng, ctrl_rng = run_generators(bs.role_seed(root, "spread", name, k))
            probe = WallProbe(sim, b.side, length) if b.follows else None
            result = run_chunked(sim, RecnaController(esn, drift_std_deg=plan.student_drift_deg, rng=ctrl_rng),
                                 length, sim_rng, watchers=[probe] if probe is not None else ())
            tasks.append(task_measures(result, b, probe)["task"])
        mean = float(np.mean(tasks))
        rows.append({"root": root, "behaviour": name, "test_steps": length, "tasks": tasks, "mean": mean,
                     "sd": float(np.std(tasks, ddof=1)), "cv": float(np.std(tasks, ddof=1) / mean) if mean else None})
    return rows


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--seeds", default="1,2")
    p.add_argument("--behaviours", default="explore,follow-left:60,seek,avoid-only")
    p.add_argument("--variants", default="10000:4,10000:16,30000:16",
                   help="demo_steps:label_samples[:input_scaling], comma-separated")
    p.add_argument("--size", type=int, default=400)
    p.add_argument("--test-steps", type=int, default=4000)
    p.add_argument("--mean-samples", type=int, default=8)
    p.add_argument("--workers", type=int, default=2)
    p.add_argument("--cache", type=Path, default=Path(tempfile.gettempdir()) / "behaviours_nmse")
    p.add_argument("--spread", help="test lengths, comma-separated: measure the run-to-run spread instead")
    p.add_argument("--streams", type=int, default=6, help="test streams per length (--spread)")
    p.add_argument("--demo-steps", type=int, default=10_000, help="the demonstration's steps (--spread)")
    p.add_argument("--learn-steps", type=int, default=0, help="INASY's learning steps (0: the study's)")
    p.add_argument("--out", type=Path)
    a = p.parse_args(argv)
    one_blas_thread()
    if a.spread:
        lengths = [int(n) for n in a.spread.split(",")]
        jobs = [(int(r), name, lengths, a) for r in a.seeds.split(",") for name in a.behaviours.split(",")]
        return _run(spread_one, jobs, a)
    variants = [(*(int(x) for x in v.split(":")[:2]), float(v.split(":")[2]) if v.count(":") == 2 else 0.0)
                for v in a.variants.split(",")]
    jobs = [(int(r), name, d, k, s, a) for r in a.seeds.split(",") for name in a.behaviours.split(",")
            for d, k, s in variants]
    return _run(run_one, jobs, a)


def _run(fn, jobs: list, a) -> int:
    rows = []
    with ProcessPoolExecutor(a.workers, initializer=exit_with_parent) as pool:
        for made in pool.map(fn, jobs):
            for row in made if isinstance(made, list) else [made]:
                rows.append(row)
                print(json.dumps({k: round(v, 3) if isinstance(v, float) else v for k, v in row.items()}), flush=True)
    if a.out:
        a.out.write_text(json.dumps(rows, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
