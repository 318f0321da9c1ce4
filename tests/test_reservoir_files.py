"""Reservoir model files: round trip, and deliberately broken files."""

from __future__ import annotations

import json
import os
import zipfile

import numpy as np
import pytest

from reservoir import ESN, ReservoirFileError


@pytest.fixture(scope="module")
def trained() -> tuple[ESN, np.ndarray]:
    rng = np.random.default_rng(0)
    U = rng.random((400, 6)).astype(np.float32)
    Y = 15 * np.tanh(U[:, 0] - U[:, 1])
    esn = ESN(input_dim=6, size=40, pools=((0.5, 0.1), (0.5, 1.0)), seed=3, index=1)
    esn.fit(U, Y, washout=20)
    return esn, U


@pytest.fixture()
def model_path(tmp_path, trained) -> str:
    path = os.fspath(tmp_path / "model.npz")
    trained[0].save(path)
    return path


def rewrite(path: str, **changes) -> None:
    """Rewrite an npz file with some entries replaced (value None drops the entry)."""
    with np.load(path, allow_pickle=False) as loaded:
        entries = {key: loaded[key] for key in loaded.files}
    for key, value in changes.items():
        if value is None:
            entries.pop(key)
        else:
            entries[key] = value
    with open(path, "wb") as handle:
        np.savez(handle, **entries)


def meta_of(path: str) -> dict:
    with np.load(path, allow_pickle=False) as loaded:
        return json.loads(str(loaded["meta"]))


@pytest.mark.parametrize("form, dtype", [("paper", "float32"), ("common", "float64")])
def test_save_load_gives_identical_outputs(tmp_path, form, dtype):
    rng = np.random.default_rng(1)
    U = rng.random((300, 4))
    esn = ESN(input_dim=4, size=30, form=form, dtype=dtype, bias_scaling=0.2, seed=8)
    esn.fit(U, U[:, 0] - U[:, 1], washout=10)
    path = tmp_path / "m.npz"
    esn.save(path)
    loaded = ESN.load(path)
    np.testing.assert_array_equal(loaded.predict(U), esn.predict(U))
    esn.reset()
    loaded.reset()
    assert [loaded.step(u) for u in U[:50]] == [esn.step(u) for u in U[:50]]
    assert loaded.config == esn.config and loaded.seed == esn.seed and loaded.index == esn.index
    assert loaded.training == esn.training and loaded.training_nmse == esn.training_nmse
    # The seed in the file regenerates the same network, so a refit draws the same noise.
    np.testing.assert_array_equal(ESN(loaded.config, seed=loaded.seed, index=loaded.index).W, esn.W)
    assert os.listdir(tmp_path) == ["m.npz"]  # no temporary file left behind


def test_file_contents_and_meta(model_path, trained):
    esn = trained[0]
    with np.load(model_path, allow_pickle=False) as loaded:
        assert set(loaded.files) == {"W", "W_in", "b", "leak", "W_out", "b_out", "meta"}
        np.testing.assert_array_equal(loaded["leak"], esn.leak)
        assert loaded["W_out"].shape == (1, 40)
    meta = meta_of(model_path)
    assert meta["format"] == "recna-esn" and meta["version"] == 1
    assert meta["form"] == "paper" and meta["spectral_radius"] == 0.9 and meta["dtype"] == "float32"
    assert meta["pools"] == [[0.5, 0.1], [0.5, 1.0]] and meta["seed"] == 3 and meta["index"] == 1
    assert meta["ridge"] == 1e-6 and meta["washout"] == 20 and meta["training_nmse"] == esn.training_nmse
    assert len(meta["training_data_sha256"]) == 64


def test_training_checksum_depends_on_the_data(trained):
    esn, U = trained
    other = ESN(esn.config, seed=3, index=1)
    other.fit(U, 15 * np.tanh(U[:, 0] - U[:, 1]), washout=20)
    assert other.training["training_data_sha256"] == esn.training["training_data_sha256"]
    other.fit(U[::-1].copy(), 15 * np.tanh(U[:, 0] - U[:, 1]), washout=20)
    assert other.training["training_data_sha256"] != esn.training["training_data_sha256"]


def test_save_requires_a_trained_readout(tmp_path):
    with pytest.raises(RuntimeError, match="trained readout"):
        ESN(input_dim=3, size=10, seed=0).save(tmp_path / "m.npz")


def test_saving_over_an_existing_file_replaces_it(model_path, trained):
    trained[0].save(model_path)
    assert ESN.load(model_path).W.shape == (40, 40)


def test_missing_file_is_file_not_found(tmp_path):
    with pytest.raises(FileNotFoundError):
        ESN.load(tmp_path / "absent.npz")


def expect_error(path, pattern: str) -> ReservoirFileError:
    with pytest.raises(ReservoirFileError, match=pattern) as info:
        ESN.load(path)
    message = str(info.value)
    assert os.fspath(path) in message and "\n" not in message
    assert isinstance(info.value, ValueError)
    return info.value


def test_truncated_file(model_path):
    data = open(model_path, "rb").read()
    with open(model_path, "wb") as handle:
        handle.write(data[: len(data) // 2])
    expect_error(model_path, "not a valid .npz file")


def test_random_bytes(tmp_path):
    path = tmp_path / "noise.npz"
    path.write_bytes(np.random.default_rng(0).bytes(5000))
    expect_error(path, "not an .npz file")


def test_empty_file(tmp_path):
    path = tmp_path / "empty.npz"
    path.write_bytes(b"")
    expect_error(path, "not an .npz file")


def test_text_file_is_not_taken_for_a_pickle(tmp_path):
    path = tmp_path / "notes.npz"
    path.write_text("just some text\n")
    error = expect_error(path, "not an .npz file")
    assert "pickle" not in str(error)


def test_single_npy_array(tmp_path):
    path = tmp_path / "array.npz"
    with open(path, "wb") as handle:
        np.save(handle, np.zeros(3))
    expect_error(path, "not an .npz file")


def test_damaged_member(model_path):
    # Corrupt the compressed/stored bytes of one member while the directory stays readable.
    with zipfile.ZipFile(model_path) as archive:
        info = archive.getinfo("W.npy")
    with open(model_path, "r+b") as handle:
        handle.seek(info.header_offset + 30 + len(info.filename) + 20)
        handle.write(b"\xff" * 64)
    expect_error(model_path, "not a valid .npz file|truncated or forged")


def test_missing_key(model_path):
    rewrite(model_path, W_out=None)
    expect_error(model_path, "missing W_out")


def test_foreign_npz(tmp_path):
    path = tmp_path / "foreign.npz"
    np.savez(path, x=np.arange(3))
    expect_error(path, "not a reservoir model: missing W, W_in")


def test_demo_file_is_not_a_model(tmp_path):
    path = tmp_path / "demo.npz"
    np.savez(path, inputs=np.zeros((5, 34), np.float32), turn=np.zeros(5, np.float32), meta=np.array("{}"))
    expect_error(path, "missing")


@pytest.mark.parametrize("meta, pattern", [
    (np.array("{not json"), "not valid JSON"),
    (np.array("[1, 2]"), "JSON object"),
    (np.arange(3), "JSON string"),
])
def test_bad_meta(model_path, meta, pattern):
    rewrite(model_path, meta=meta)
    expect_error(model_path, pattern)


def test_wrong_format_tag_and_version(model_path):
    meta = meta_of(model_path)
    rewrite(model_path, meta=np.array(json.dumps({**meta, "format": "something-else"})))
    expect_error(model_path, "format tag is 'something-else'")
    rewrite(model_path, meta=np.array(json.dumps({**meta, "version": 99})))
    expect_error(model_path, "unsupported format version 99")
    rewrite(model_path, meta=np.array(json.dumps({k: v for k, v in meta.items() if k != "form"})))
    expect_error(model_path, "meta lacks form")
    rewrite(model_path, meta=np.array(json.dumps({**meta, "form": "sideways"})))
    expect_error(model_path, "bad configuration")


@pytest.mark.parametrize("key, value, pattern", [
    ("W", np.zeros((40, 39)), r"W has shape \(40, 39\)"),
    ("W_in", np.zeros((40, 5)), r"W_in has shape \(40, 5\), expected \(40, 6\)"),
    ("leak", np.ones(39), r"leak has shape"),
    ("W_out", np.zeros((2, 40)), r"W_out has shape"),
    ("b", np.full(40, np.nan), "NaN"),
    ("leak", np.zeros(40), r"leak rates must lie in \(0, 1\]"),
    ("W", np.array(["a"] * 1600).reshape(40, 40), "dtype"),
])
def test_wrong_shapes_and_values(model_path, key, value, pattern):
    rewrite(model_path, **{key: value})
    expect_error(model_path, pattern)


def test_annotations_round_trip_and_a_model_without_them_loads_with_none(tmp_path, model_path, trained):
    esn = trained[0]
    assert "annotations" not in meta_of(model_path) and ESN.load(model_path).annotations == {}
    esn.annotations = {"columns": ["a", "b"], "scale": 2.0}
    try:
        path = os.fspath(tmp_path / "annotated.npz")
        esn.save(path)
    finally:
        esn.annotations = {}
    assert ESN.load(path).annotations == {"columns": ["a", "b"], "scale": 2.0}


def test_annotations_that_are_not_an_object_are_rejected(model_path):
    meta = meta_of(model_path)
    meta["annotations"] = ["not", "an", "object"]
    rewrite(model_path, meta=np.array(json.dumps(meta)))
    with pytest.raises(ReservoirFileError, match="annotations must be a JSON object"):
        ESN.load(model_path)
