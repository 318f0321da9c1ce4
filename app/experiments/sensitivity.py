"""``recna study sensitivity``: one-at-a-time sweeps of the choices the paper never states.

Each setting changes one unstated choice from this reconstruction's default (:data:`DEFAULT`):
the sensor noise's SD (``RobotParams.noise_std``; the paper's N(0, 60) read as an SD), noise on
rays that hit nothing (``noise_on_miss``, off), the speed (``speed``, 6 d.u. per step), the
reservoir's bias (``ESNConfig.bias_scaling``, 0) and where the spectral radius is set
(``ESNConfig.radius_of``: on W, or on the leaky update's Jacobian diag(1 - a) + diag(a) W; RECNA1's
leak 1 makes the Jacobian W itself, so only RECNA2 and RECNA3 change). A setting is an ablation
plan (``app.experiments.ablation.AblationPlan`` with its ``robot`` and ``reservoir`` overrides)
run by the ablation's engine for the paper's method and the lab's: the same teachers,
demonstrations, fits, tests, job cache and bootstrap, one folder ``settings/NAME`` each, all of
them sharing ``DIR/runs`` (the teachers and jobs), so a setting that changes only the reservoir
reuses the default's teachers and INASY's tests, and a rerun runs only what is new.

Per setting the verdicts (``app.experiments.verdicts``) of the ablation-level claims
(:func:`setting_verdicts`), and a flip table: which of them differ from the default setting's.
"""

from __future__ import annotations

import threading
import time
from concurrent.futures import Executor, ThreadPoolExecutor
from dataclasses import asdict, dataclass, replace
from pathlib import Path
from typing import Any, Callable, Sequence

from app.experiments.ablation import AblationPlan, run_ablation
from app.experiments.ablation_verdicts import against_inasy, smoothness, timescales
from app.experiments import verdicts as v
from app.experiments.jobcache import record_launch
from app.experiments.plan import E2_REQUIRED
from reservoir import ESNConfig
from sim import RobotParams

SWEEPS = ("noise", "miss", "speed", "bias", "radius")
VARIANTS = ("paper", "lab")
_ROBOT = RobotParams()


@dataclass(frozen=True)
class Setting:
    """One setting of a sweep: its name, the sweep it belongs to, and its overrides of the
    robot's parameters and of every fitted reservoir (() where it keeps the default)."""

    name: str
    sweep: str
    robot: tuple[tuple[str, Any], ...] = ()
    reservoir: tuple[tuple[str, Any], ...] = ()
    what: str = ""


DEFAULT = Setting("default", "default", what=f"noise SD {_ROBOT.noise_std:g} d.u., no noise on missed rays, speed "
                  f"{_ROBOT.speed:g} d.u./step, bias 0, spectral radius 0.9 on W")


@dataclass(frozen=True)
class SensitivityPlan:
    """The sweeps and their values; ``base`` sizes every setting's ablation.

    Attributes:
        base: the ablation plan of every setting (step and network counts, bootstrap).
        sweeps: which of :data:`SWEEPS` to run (the default setting always runs).
        noise_sds: sensor noise SDs in d.u. (``RobotParams.noise_std``; 60, the default, is the
            default setting itself).
        speeds: d.u. per step (``RobotParams.speed``; below the robot's radius, 15).
        bias: the nonzero bias: b uniform in [-bias, bias] (``ESNConfig.bias_scaling``; 0.2, the
            size of a nonzero input weight, the paper's +-0.2).
        jacobian_radii: spectral radii set on the leaky Jacobian J = diag(1 - a) + diag(a) W
            (``ESNConfig.radius_of`` "jacobian"), one setting each. The paper's 0.9 there leaves
            RECNA2 and RECNA3 no recurrent weights: a pool of leak 0.1 puts 0.9 on J's diagonal
            already, so rho(J) = 0.9 only with W = 0 (rho(W) = 0.9, today's reading, gives their J
            0.98-1.0). RECNA1's leak 1 makes J = W, so at 0.9 its networks and jobs are the
            default's; another radius also sets RECNA1's rho(W) to it.
    """

    base: AblationPlan = AblationPlan()
    sweeps: tuple[str, ...] = SWEEPS
    noise_sds: tuple[float, ...] = (0.0, 7.75, 30.0, 60.0, 120.0)
    speeds: tuple[float, ...] = (3.0, 6.0, 12.0)
    bias: float = 0.2
    jacobian_radii: tuple[float, ...] = (0.9,)

    def __post_init__(self) -> None:
        unknown = sorted(set(self.sweeps) - set(SWEEPS))
        if unknown:
            raise ValueError(f"unknown sweep {unknown[0]!r}; known: {', '.join(SWEEPS)}")
        for sd in self.noise_sds:
            RobotParams(noise_std=sd)
        for speed in self.speeds:
            RobotParams(speed=speed)
        if not self.bias > 0:
            raise ValueError(f"bias must be > 0 (0 is the default setting), got {self.bias}")
        for r in self.jacobian_radii:
            if not 0.9 <= r:
                raise ValueError(f"a radius on the Jacobian must be >= 0.9 (the leak floor of a pool of leak 0.1), "
                                 f"got {r:g}")

    def settings(self) -> list[Setting]:
        """The default first, then each sweep's settings that differ from it, in sweep order."""
        out = [DEFAULT]
        if "noise" in self.sweeps:
            out += [Setting(f"noise SD {sd:g}", "noise", robot=(("noise_std", float(sd)),),
                            what=f"sensor noise SD {sd:g} d.u.") for sd in self.noise_sds if sd != _ROBOT.noise_std]
        if "miss" in self.sweeps:
            out.append(Setting("noise on missed rays", "miss", robot=(("noise_on_miss", True),),
                               what="noise also on rays that hit nothing within range"))
        if "speed" in self.sweeps:
            out += [Setting(f"speed {s:g}", "speed", robot=(("speed", float(s)),), what=f"{s:g} d.u. per step")
                    for s in self.speeds if s != _ROBOT.speed]
        if "bias" in self.sweeps:
            out.append(Setting(f"bias {self.bias:g}", "bias", reservoir=(("bias_scaling", float(self.bias)),),
                               what=f"reservoir bias uniform in [-{self.bias:g}, {self.bias:g}]"))
        if "radius" in self.sweeps:
            paper = ESNConfig.preset("RECNA1", input_dim=1).spectral_radius
            out += [Setting(f"radius {r:g} on the Jacobian", "radius",
                            reservoir=(("radius_of", "jacobian"),) + ((("spectral_radius", float(r)),) if r != paper else ()),
                            what=f"rho(diag(1 - a) + diag(a) W) = {r:g} for RECNA2 and RECNA3"
                                 + (" (their W = 0: the leak floor); RECNA1's leak 1 makes J = W, its networks the "
                                    "default's" if r == paper else f"; RECNA1 (J = W): rho(W) = {r:g}"))
                    for r in self.jacobian_radii]
        return out

    def to_dict(self) -> dict[str, Any]:
        return {**asdict(self), "settings": [asdict(s) for s in self.settings()]}


def slug(name: str) -> str:
    """A setting's folder name: "noise SD 7.75" -> "noise_SD_7.75"."""
    return name.replace(" ", "_")


def setting_verdicts(table: dict[str, Any]) -> list[dict[str, Any]]:
    """The ablation-level claims of one setting's table: RECNA1 against INASY in E1 (collisions at
    most 1.5 x), E2 (collisions at most 1.5 x, the E1 rule; and below the reproduce claim's bar
    per 10,000 steps), E3 (collisions at most 2 x, captures at least 0.5 x), smoothness against
    the shadow teacher on RECNA1's own E1 paths, and the E2 timescale order RECNA1 > RECNA2 >
    RECNA3 collisions where the timescales were fitted (both paired differences above 0)."""
    out = [e for e in against_inasy(table) + smoothness(table) if e["is_claim"]]
    out += [e for e in timescales(table) if e["is_claim"] and e["claim"].startswith("E2")]
    for row in table["variants"]:
        roots = row["root_seeds"]
        a, b = row["metrics"]["E2 collisions per 10k"]["values"], row["metrics"]["E2 INASY collisions per 10k"]["values"]
        units = f"{len(roots)} root seeds"
        e2 = v.against_reference(a, b, 1.5, "below", what="E2 collisions per 10k of RECNA1", of="INASY",
                                 rng=v.resampler(roots, "inasy E2 collisions per 10k", 2), units=units)
        bar = E2_REQUIRED["RECNA1"]
        absolute = v.one_sample(a, bar, "below", tested="E2 collisions per 10k of RECNA1",
                                rng=v.resampler(roots, "E2 bar RECNA1", 2), units=units)
        out += [{"method": row["name"], "claim": "E2: RECNA1's collisions at most 1.5 x INASY's", "is_claim": True,
                 "seeds": len(roots), **e2},
                {"method": row["name"], "claim": f"E2: RECNA1's collisions below {bar:g} per 10k", "is_claim": True,
                 "seeds": len(roots), **absolute}]
    order = {name: i for i, name in enumerate(VARIANTS)}
    return sorted(out, key=lambda e: order.get(e["method"], len(order)))


def flips(results: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """Every verdict of a setting that differs from the default setting's (the first result)."""
    base = {(e["method"], e["claim"]): e for e in results[0]["verdicts"]}
    out = []
    for r in results[1:]:
        for e in r["verdicts"]:
            ref = base.get((e["method"], e["claim"]))
            if ref is not None and ref["verdict"] != e["verdict"]:
                out.append({"setting": r["setting"]["name"], "method": e["method"], "claim": e["claim"],
                            "default": ref["verdict"], "now": e["verdict"], "default_value": ref["value"],
                            "value": e["value"], "interval": e["interval"], "default_interval": ref["interval"]})
    return out


Progress = Callable[[str, str, int, int], None]


def run_sensitivity(out_dir: str | Path, plan: SensitivityPlan, seeds: Sequence[int], executor: Executor, *,
                    progress: Progress | None = None, command: str | None = None) -> dict[str, Any]:
    """Run every setting of ``plan`` under ``seeds``; write ``sensitivity.md`` and
    ``sensitivity.json`` (and each setting's ``settings/NAME/ablation.*``); return the latter.

    The settings run side by side (one thread each submits its jobs to ``executor``), except those
    that change only the reservoir: they run after the default in its thread, so they find the
    default's teachers and INASY's tests cached rather than making them a second time."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    started = time.perf_counter()
    settings = plan.settings()
    lock = threading.Lock()

    def run(setting: Setting) -> dict[str, Any]:
        def tell(stage: str, done: int, total: int, _item: str) -> None:
            if progress is not None:
                with lock:
                    progress(setting.name, stage, done, total)

        sub = replace(plan.base, robot=setting.robot, reservoir=setting.reservoir)
        return run_ablation(out / "settings" / slug(setting.name), sub, seeds, executor, variants=VARIANTS,
                            progress=tell, command=command, runs=out / "runs")

    chains = [[s for s in settings if not s.robot]] + [[s] for s in settings if s.robot]
    tables: dict[str, dict] = {}
    with ThreadPoolExecutor(max_workers=len(chains)) as threads:
        def chain(items: list[Setting]) -> None:
            for s in items:
                tables[s.name] = run(s)

        for fut in [threads.submit(chain, c) for c in chains]:
            fut.result()
    results = [{"setting": asdict(s), "folder": f"settings/{slug(s.name)}", "seconds": tables[s.name]["seconds"],
                "new_jobs": tables[s.name]["new_jobs"] + tables[s.name]["new_teachers"],
                "verdicts": setting_verdicts(tables[s.name]), "variants": _summary(tables[s.name])}
               for s in settings]
    seconds = round(time.perf_counter() - started, 1)
    launches = record_launch(out / "runs" / "launches.json", command=command, seconds=seconds,
                             new_jobs=sum(r["new_jobs"] for r in results))
    table = {"plan": plan.to_dict(), "seeds": list(seeds), "command": command, "seconds": seconds,
             "launches": launches, "total_seconds": round(sum(x["seconds"] for x in launches), 1),
             "interval": tables[DEFAULT.name]["interval"], "results": results, "flips": flips(results)}
    from app.experiments.sensitivity_report import write_sensitivity

    write_sensitivity(out, table)
    return table


#: The metrics of each setting's summary (students' and teachers', the mean and interval over root seeds).
SUMMARY = ("E1 collisions per 10k", "E1 INASY collisions per 10k", "E2 collisions per 10k",
           "E2 INASY collisions per 10k", "E3 captures per 100k", "E3 INASY captures per 100k",
           "E3 collisions per 100k", "E3 INASY collisions per 100k", "E1 roughness (deg/step)",
           "E1 shadow teacher's roughness on the student's path (deg/step)", "E2 collisions per 10k, RECNA2",
           "E2 collisions per 10k, RECNA3")


def _summary(table: dict[str, Any]) -> dict[str, dict[str, dict]]:
    return {row["name"]: {m: row["metrics"][m] for m in SUMMARY if m in row["metrics"]} for row in table["variants"]}
