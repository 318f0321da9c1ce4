"""``recna fit``: train a RECNA reservoir on recorded demonstrations (sensor inputs -> turn)."""

from __future__ import annotations

import argparse
import json
import os
import time
import zipfile
from typing import Any

import numpy as np

from app.errors import UsageError
from app.output import emit, progress as progress_bar
from reservoir import ESN, PRESETS, ESNConfig, ReservoirFileError, format_pools, parse_pools

NAME = "fit"
HELP = "Train a reservoir (RECNA1/2/3 or custom) on demonstration files and save the model (.npz)."

INPUT_DIM = 34
DEMO_KEYS = ("inputs", "turn", "pose", "collision", "capture", "meta")


class DemoFileError(ValueError):
    """A demonstration file that cannot be used for training; the message names the file."""

    def __init__(self, path: str, problem: str) -> None:
        super().__init__(f"{path}: {problem}")


ERRORS = (ReservoirFileError, DemoFileError)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--demo", action="append", required=True, metavar="DEMO.npz",
                        help="demonstration file (repeat for several; each is its own sequence)")
    parser.add_argument("--config", default="RECNA1", type=str.upper, choices=sorted(PRESETS),
                        help="Table 2 preset (default RECNA1)")
    parser.add_argument("--size", type=int, help="override the number of reservoir units")
    parser.add_argument("--pools", help='override the pools, "fraction:leak,...", e.g. "0.5:0.1,0.5:1"')
    parser.add_argument("--spectral-radius", type=float, help="override the spectral radius (0.9)")
    parser.add_argument("--form", choices=("paper", "common"), help="state update form (default paper)")
    parser.add_argument("--dtype", choices=("float32", "float64"), help="simulation dtype (default float32)")
    parser.add_argument("--ridge", type=float, default=1e-6, help="per-sample ridge (default 1e-6)")
    parser.add_argument("--washout", type=int, default=100, help="steps dropped per demo (default 100)")
    parser.add_argument("--state-noise", type=float, default=1e-6,
                        help="variance of the training state noise (default 1e-6)")
    parser.add_argument("--seed", type=int, default=0, help="root seed of the random networks (default 0)")
    parser.add_argument("--index", type=int, default=0, help="which network of that seed (default 0)")
    parser.add_argument("--out", required=True, metavar="MODEL.npz", help="where to write the model")
    parser.add_argument("--json", action="store_true", help="print one JSON object as the last line")


def run(args: argparse.Namespace) -> int:
    config = _config_from_args(args)
    if args.index < 0:
        raise UsageError(f"--index must be >= 0, got {args.index}")
    if args.washout < 0:
        raise UsageError(f"--washout must be >= 0, got {args.washout}")
    out_folder = os.path.dirname(os.path.abspath(args.out))
    if not os.path.isdir(out_folder):
        raise UsageError(f"--out {args.out}: folder {out_folder} does not exist")
    sequences = [read_demo(path, washout=args.washout) for path in args.demo]
    total_steps = sum(len(turn) for _, turn in sequences)

    started = time.perf_counter()
    esn = ESN(config, seed=args.seed, index=args.index)
    with progress_bar(100, "fitting") as bar:
        def report(fraction: float) -> None:
            bar.update(round(100 * fraction) - bar.n)

        try:
            training_nmse = esn.fit(sequences, washout=args.washout, ridge=args.ridge,
                                    state_noise=args.state_noise, progress=report)
        except ValueError as exc:
            raise UsageError(str(exc)) from None
    seconds = time.perf_counter() - started
    esn.save(args.out)

    summary: dict[str, Any] = {
        "command": NAME, "out": args.out, "demos": list(args.demo), "config": args.config,
        "size": config.size, "pools": format_pools(config.pools), "spectral_radius": config.spectral_radius,
        "form": config.form, "dtype": config.dtype, "seed": args.seed, "index": args.index,
        "ridge": args.ridge, "washout": args.washout, "state_noise": args.state_noise,
        "steps": total_steps, "training_steps": esn.training["training_steps"],
        "training_nmse": training_nmse, "seconds": round(seconds, 4),
    }
    human = (f"trained {args.config} ({config.size} units, pools {format_pools(config.pools)}, "
             f"form {config.form}) on {total_steps} steps from {len(sequences)} demo(s), washout "
             f"{args.washout}\ntraining NMSE {training_nmse:.6g} in {seconds:.2f} s -> {args.out}")
    emit(summary, human, as_json=args.json)
    return 0


def _config_from_args(args: argparse.Namespace) -> ESNConfig:
    overrides: dict[str, Any] = {}
    try:
        if args.pools is not None:
            overrides["pools"] = parse_pools(args.pools)
        for name in ("size", "spectral_radius", "form", "dtype"):
            value = getattr(args, name)
            if value is not None:
                overrides[name] = value
        return ESNConfig.preset(args.config, input_dim=INPUT_DIM, **overrides)
    except ValueError as exc:
        raise UsageError(str(exc)) from None


def read_demo(path: str, *, washout: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """Read and validate a demonstration file; return (inputs (T, 34) float32, turn (T,) float32).

    The file must hold ``inputs`` (T, 34), ``turn`` (T,), ``pose`` (T, 3) (floating point),
    ``collision`` and ``capture`` (T,) bool, and ``meta`` (a JSON object as a string), with
    T > ``washout``.
    """
    if not os.path.exists(path):
        raise FileNotFoundError(2, "No such file or directory", path)
    try:
        loaded = np.load(path, allow_pickle=False)
    except (OSError, ValueError, EOFError, zipfile.BadZipFile) as exc:
        raise DemoFileError(path, f"not a readable .npz file ({exc})") from None
    if not isinstance(loaded, np.lib.npyio.NpzFile):
        raise DemoFileError(path, "not an .npz archive (a single .npy array)")
    with loaded:
        missing = [key for key in DEMO_KEYS if key not in loaded.files]
        if missing:
            raise DemoFileError(path, f"not a demonstration: missing {', '.join(missing)}")
        try:
            data = {key: loaded[key] for key in DEMO_KEYS}
        except (OSError, ValueError, EOFError, zipfile.BadZipFile) as exc:
            raise DemoFileError(path, f"damaged archive ({exc})") from None
    inputs, turn = data["inputs"], data["turn"]
    if inputs.ndim != 2 or inputs.shape[1] != INPUT_DIM:
        raise DemoFileError(path, f"inputs has shape {inputs.shape}, expected (T, {INPUT_DIM})")
    steps = inputs.shape[0]
    expected = {"turn": (steps,), "pose": (steps, 3), "collision": (steps,), "capture": (steps,)}
    for key, shape in expected.items():
        if data[key].shape != shape:
            raise DemoFileError(path, f"{key} has shape {data[key].shape}, expected {shape} (T = {steps})")
    for key in ("inputs", "turn", "pose"):
        if data[key].dtype.kind != "f":
            raise DemoFileError(path, f"{key} has dtype {data[key].dtype}, expected floating point (float32)")
        if not np.all(np.isfinite(data[key])):
            raise DemoFileError(path, f"{key} contains NaN or infinite values")
    for key in ("collision", "capture"):
        if data[key].dtype != np.bool_:
            raise DemoFileError(path, f"{key} has dtype {data[key].dtype}, expected bool")
    meta = data["meta"]
    if meta.shape != () or meta.dtype.kind != "U":
        raise DemoFileError(path, "meta must be a JSON string")
    try:
        if not isinstance(json.loads(str(meta)), dict):
            raise DemoFileError(path, "meta must be a JSON object")
    except json.JSONDecodeError as exc:
        raise DemoFileError(path, f"meta is not valid JSON ({exc.msg})") from None
    if steps <= washout:
        raise DemoFileError(path, f"{steps} steps, not more than the washout {washout}")
    return inputs.astype(np.float32, copy=False), turn.astype(np.float32, copy=False)
