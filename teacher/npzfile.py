"""Plain, versioned ``.npz`` files: arrays plus a JSON ``meta`` string; never pickle.

Shared by teacher files and demonstrations (and readable by anything that sniffs the format tag).
"""

from __future__ import annotations

import json
import os
import zipfile
from pathlib import Path

import numpy as np

from worlds.fileio import atomic_savez

MAX_META_CHARS = 1_000_000


def meta_array(meta: dict) -> np.ndarray:
    """The metadata as a 0-d unicode array (loads with ``allow_pickle=False``)."""
    return np.array(json.dumps(meta, sort_keys=True))


def write_npz(path: str | os.PathLike, meta: dict, **arrays: np.ndarray) -> Path:
    """Write ``arrays`` and ``meta`` atomically (temporary file, fsync, rename)."""
    return atomic_savez(path, meta=meta_array(meta), **arrays)


def read_npz(path: str | os.PathLike, error: type[ValueError]) -> tuple[dict[str, np.ndarray], dict]:
    """Read every array and the decoded ``meta`` of an npz file.

    Any problem (missing, unreadable, not a zip, truncated, pickled objects, no or bad ``meta``)
    raises ``error("<path>: <problem>")``.
    """
    path = Path(path)
    name = str(path)
    if not path.exists():
        raise error(f"{name}: no such file")
    if path.is_dir():
        raise error(f"{name}: is a folder, not a file")
    try:
        with open(path, "rb") as f:
            magic = f.read(4)
    except OSError as exc:
        raise error(f"{name}: cannot be read ({exc.strerror or exc})") from None
    if magic != b"PK\x03\x04":
        raise error(f"{name}: not an .npz file (no zip archive header)")
    try:
        with np.load(path, allow_pickle=False) as data:
            arrays = {key: data[key] for key in data.files}
    except zipfile.BadZipFile as exc:
        raise error(f"{name}: not a valid .npz file (corrupt or truncated: {exc})") from None
    except ValueError as exc:
        text = str(exc)
        if "allow_pickle" in text or "Object arrays" in text:
            raise error(f"{name}: holds pickled objects, which are refused") from None
        raise error(f"{name}: not a valid .npz file ({' '.join(text.split())})") from None
    except (EOFError, OSError, KeyError, zipfile.LargeZipFile) as exc:
        raise error(f"{name}: cannot be read ({type(exc).__name__}: {' '.join(str(exc).split())})") from None
    if not isinstance(arrays, dict) or "meta" not in arrays:
        raise error(f"{name}: no 'meta' entry (not a RECNA Lab file)")
    raw = arrays.pop("meta")
    if raw.ndim != 0 or raw.dtype.kind != "U" or len(str(raw[()])) > MAX_META_CHARS:
        raise error(f"{name}: 'meta' is not a JSON string")
    try:
        meta = json.loads(str(raw[()]))
    except json.JSONDecodeError as exc:
        raise error(f"{name}: 'meta' is not valid JSON ({exc.msg})") from None
    if not isinstance(meta, dict):
        raise error(f"{name}: 'meta' is not a JSON object")
    return arrays, meta


def read_meta(path: str | os.PathLike, error: type[ValueError]) -> dict:
    """Only the ``meta`` of an npz file (same errors as :func:`read_npz`)."""
    return read_npz(path, error)[1]
