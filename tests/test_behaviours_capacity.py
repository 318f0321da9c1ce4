"""The capacity verdicts of ``recna study behaviours`` on synthetic tests (app.experiments.behaviours_capacity)."""

from __future__ import annotations

from app.experiments.behaviours_capacity import capacity_curve, floor, holds_up_to

SEEDS = range(1, 9)
NAMES = ["a", "b", "c"]


def _rows(shared_of, solo=lambda name, seed: 1.0 + 0.01 * seed, setting="trained"):
    """Tests of size 100: solo and supervisor for every behaviour, shared k for k = 1..3."""
    rows = []
    for seed in SEEDS:
        for name in NAMES:
            rows.append({"seed": seed, "size": 100, "readout": "solo", "k": 1, "behaviour": name,
                         "setting": setting, "task": solo(name, seed)})
            rows.append({"seed": seed, "size": None, "readout": "supervisor", "k": 1, "behaviour": name,
                         "setting": setting, "task": 2.0 + 0.01 * seed})
        for k in range(1, 4):
            for name in NAMES[:k]:
                rows.append({"seed": seed, "size": 100, "readout": "shared", "k": k, "behaviour": name,
                             "setting": setting, "task": shared_of(k, name, seed) * solo(name, seed)})
    return rows


def test_holds_two_and_fails_at_three_when_the_third_collapses():
    rows = _rows(lambda k, name, seed: 0.3 + 0.02 * (seed % 3) if name == "c" else 0.97 + 0.01 * (seed % 2))
    curve = capacity_curve(rows, NAMES, 100, "trained", 0.8)
    assert [p["verdict"] for p in curve] == ["holds", "holds", "fails"]
    assert [q["verdict"] for q in curve[2]["parts"]] == ["held", "held", "not held"]
    assert curve[0]["seeds"] == list(SEEDS)
    low, high = curve[2]["parts"][2]["interval"]
    assert low < 0.33 < high < 0.8
    assert holds_up_to(curve) == {"holds": 2, "first_fail": 3, "unresolved": [], "tested": 3}


def test_an_interval_across_the_bar_is_unresolved_and_stops_the_count():
    spread = [0.3, 1.3, 0.5, 1.2, 0.4, 1.4, 0.6, 1.1]              # mean 0.85, wide
    rows = _rows(lambda k, name, seed: spread[seed - 1] if (k, name) == (2, "b") else 1.0)
    curve = capacity_curve(rows, NAMES, 100, "trained", 0.8)
    assert [p["verdict"] for p in curve] == ["holds", "unresolved", "holds"]
    low, high = curve[1]["parts"][1]["interval"]
    assert low < 0.8 < high
    assert holds_up_to(curve) == {"holds": 1, "first_fail": None, "unresolved": [2], "tested": 3}


def test_the_setting_and_missing_tests_are_respected():
    rows = _rows(lambda k, name, seed: 1.0, setting="unseen")
    assert capacity_curve(rows, NAMES, 100, "trained", 0.8) == []
    unseen = capacity_curve([r for r in rows if not (r["readout"] == "shared" and r["k"] == 3)], NAMES, 100,
                            "unseen", 0.8)
    assert [p["k"] for p in unseen] == [1, 2]


def test_the_floor_compares_solo_with_its_supervisor_on_the_same_seeds():
    entries = floor(_rows(lambda k, name, seed: 1.0), NAMES, 100, "trained", 0.8)
    assert [e["behaviour"] for e in entries] == NAMES
    for e in entries:        # solo ~1.05 against the supervisor's ~2.05: about half, below 0.8
        assert e["verdict"] == "not held" and 0.45 < e["value"] < 0.55 and e["seeds"] == list(SEEDS)
    kept = floor(_rows(lambda k, name, seed: 1.0, solo=lambda name, seed: 2.0 + 0.01 * seed), NAMES, 100,
                 "trained", 0.8)
    assert all(e["verdict"] == "held" for e in kept)
