"""``recna check-world``: summary, --json, and one-line errors with exit status 2."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from app.cli import main

REPO = Path(__file__).resolve().parents[1]
BAD_DOC = {
    "schema": "recna-world", "version": 1, "name": "bad", "bounds": [0, 0, 1000, 800],
    "start": {"pose": [100, 400, 0]},
    "entities": [{"kind": "obstacle", "geometry": {"type": "Polygon", "coordinates": [
        [[400, 300], [600, 500], [600, 300], [400, 500], [400, 300]]]}}],
}


@pytest.fixture
def bad_file(tmp_path) -> Path:
    path = tmp_path / "bad.json"
    path.write_text(json.dumps(BAD_DOC))
    return path


@pytest.mark.parametrize("name, counts", [
    ("E1", (0, 3, 0)), ("E2", (1, 6, 0)), ("E3", (0, 3, 8)), ("E4", (0, 2, 1)),
])
def test_builtin_summary(capsys, name, counts):
    assert main(["check-world", name]) == 0
    out, err = capsys.readouterr()
    assert err == ""
    lines = out.splitlines()
    assert lines[0] == f"{name}: valid"
    walls, obstacles, targets = counts
    assert f"walls      {walls}" in out
    assert f"obstacles  {obstacles}" in out
    assert f"targets    {targets}" in out
    assert "free area" in out


def test_json_last_line(capsys):
    assert main(["check-world", "E4", "--json"]) == 0
    out, _ = capsys.readouterr()
    summary = json.loads(out.strip().splitlines()[-1])
    assert summary["valid"] is True
    assert summary["name"] == "E4"
    assert summary["counts"] == {"wall": 0, "obstacle": 2, "target": 1}
    assert summary["respawn"] == {"after": [3000, 4000]}
    assert summary["bounds"] == [0.0, 0.0, 1200.0, 800.0]
    assert summary["free_area"] > 0


def test_a_saved_file_checks_like_the_builtin(tmp_path, capsys):
    from worlds import load_world, save_world

    path = save_world(load_world("E2"), tmp_path / "copy.json")
    assert main(["check-world", str(path), "--json"]) == 0
    summary = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert summary["source"] == str(path)
    assert summary["counts"]["obstacle"] == 6


def _assert_one_error_line(err: str, *needles: str):
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert lines[0].startswith("recna check-world: error: "), err
    assert "Traceback" not in err
    for needle in needles:
        assert needle in lines[0], err


def test_bad_file_exit_2_one_line(bad_file, capsys):
    assert main(["check-world", str(bad_file)]) == 2
    out, err = capsys.readouterr()
    assert out == ""
    _assert_one_error_line(err, str(bad_file), "entities[0].geometry", "self-intersection")


def test_bad_file_with_json_flag_still_errors_on_stderr(bad_file, capsys):
    assert main(["check-world", str(bad_file), "--json"]) == 2
    out, err = capsys.readouterr()
    assert out == ""
    _assert_one_error_line(err, str(bad_file))


@pytest.mark.parametrize("kind", ["missing", "folder", "malformed"])
def test_file_level_errors_exit_2(tmp_path, capsys, kind):
    path = tmp_path / "w.json"
    if kind == "folder":
        path.mkdir()
    elif kind == "malformed":
        path.write_text('{"schema": ')
    assert main(["check-world", str(path)]) == 2
    _assert_one_error_line(capsys.readouterr().err, str(path))


def test_missing_argument_is_a_usage_error(capsys):
    with pytest.raises(SystemExit) as info:
        main(["check-world"])
    assert info.value.code == 2
    assert "Traceback" not in capsys.readouterr().err


def test_real_subprocess(bad_file):
    proc = subprocess.run([sys.executable, "-m", "app", "check-world", str(bad_file)],
                          cwd=REPO, capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2, proc.stderr
    assert proc.stdout == ""
    _assert_one_error_line(proc.stderr, str(bad_file), "entities[0].geometry")
