"""Every random stream of the project's runs, named: a run's streams and an experiment's roles.

A run of seed ``s`` draws from named children of ``SeedSequence(s)`` (:data:`RUN_STREAMS`,
:func:`run_stream`).

Every random stream of ``recna reproduce`` and ``recna study ablation`` comes from one root seed
through a named role: role ``name`` with keys ``k...`` is the seed sequence
``SeedSequence(root, spawn_key=(ROLES[name], *k))``, a child of ``SeedSequence(root)``. Trials
take plain integer seeds (they cross process and cluster boundaries, and are written into the
files they make), so a role hands its child's first 63 generated bits on as that integer
(:func:`role_seed`); inside a trial every generator is again a spawned child of
``SeedSequence(that seed)`` (:func:`run_generators`, :func:`label_generator`,
``reservoir.init.network_seed_sequence``). Two root seeds thus share no stream, and no role of
one root is another role's integer offset (docs/architecture.md lists the roles).

The keys of a role: a teacher index ``j`` (0 is the run's main teacher of that world, 1... the
further E1 teachers), and for tests the run index ``k``. INASY's run ``k`` and RECNA network
``k``'s test use the same test stream (common random numbers: both meet the same sensor noise).
"""

from __future__ import annotations

import numpy as np

#: Role name -> its first spawn-key entry. Fixed forever: changing a number changes every run.
ROLES: dict[str, int] = {
    "learn E1": 0,            # (j,): teacher j's learning from scratch in E1
    "learn E3": 1,            # (j,): in E3
    "demo E1": 2,             # (j,): teacher j's recorded demonstration (and its label re-sensings)
    "demo E3": 3,
    "second demo E1": 4,      # (j,): a second demonstration by the same teacher (held-out NMSE)
    "second demo E3": 5,
    "networks E1": 6,         # (j,): the reservoirs fitted on teacher j's E1 demonstration
    "networks E3": 7,         # (j,): on the E3 demonstration
    "test E1 long": 8,        # (): the long E1 test
    "test E1": 9,             # (k,): the k-th short E1 test
    "test E2": 10,            # (k,): the k-th E2 test
    "test E3": 11,            # (k,): the k-th long E3 test
    "test E4": 12,            # (): the E4 test
    "bootstrap": 13,          # (): resampling of root seeds for intervals
    # recna study behaviours (app/experiments/behaviours_study.py); b = crc32 of a behaviour's name
    "behaviours learn": 100,      # (b,): the INASY teacher of behaviour b learning from scratch
    "behaviours record": 101,     # (b,): b's demonstration
    "behaviours labels": 102,     # (b,): its label re-sensings
    "behaviours network": 103,    # (size, kind): the context (kind 0) or sensor-only (1) reservoir
    "behaviours harvest": 104,    # (size, kind, b): the state noise while harvesting b's demonstration
    "behaviours test": 105,       # (b,): b's closed-loop test; every readout of b meets the same stream
    "behaviours shadow": 106,     # (b,): the supervisor shadowing that test
    "behaviours switch": 107,     # (a, b): the switch from a to b
    "behaviours test unseen": 108,    # (b,): b's closed-loop test in a world it was not trained in
    "behaviours shadow unseen": 109,  # (b,): the supervisor shadowing that test
    "behaviours sensings": 115,   # (b, w): the shadow's fresh sensings for its mean command, w = crc32 of the world
    "behaviours spread": 116,     # (b, k): the k-th test stream of b's run-to-run spread (docs/studies/behaviours_nmse.py)
    # recna study localization (app/experiments/localization*.py); w = crc32 of a world's name
    "localization learn": 110,    # (w,): the INASY teacher learning in world w (the driver's teacher)
    "localization demo": 111,     # (w,): its demonstration, which the RECNA driver is fitted on
    "localization network": 112,  # (w,): the driver's reservoir
    "localization run": 113,      # (w, k): the k-th recorded run in world w (decoders fitted on some, scored on the others)
    "localization ica": 114,      # (w,): FastICA's random start in world w
    # docs/studies/teacher_spread.py: INASY's spread across learning seeds (docs/teacher.md)
    "spread learn E1": 200,       # (i,): learning seed i in E1
    "spread learn E3": 201,       # (i,): in E3
    "spread test E1": 202,        # (k,): the k-th 100,000-step test in E1; every teacher meets the same stream
    "spread test E3": 203,        # (k,): in E3
    # recna study learners (app/experiments/learners_study.py); l = crc32 of a learner's name, w = 1 (E1) or 3 (E3)
    "learners init": 210,         # (l, w, k): instance k's initial weights and batches (a learner other than the ESN)
    "learners dagger": 211,       # (r, w, k, round): a DAgger row r's student driving, round `round`; r = crc32 of the row
    "learners test E4": 212,      # (k,): the k-th E4 test (instance k of every row meets it)
}


def role_sequence(root: int, role: str, *keys: int) -> np.random.SeedSequence:
    """The seed sequence of ``role`` (with ``keys``) under root seed ``root``."""
    if role not in ROLES:
        raise KeyError(f"unknown random role {role!r}; known: {', '.join(ROLES)}")
    if any(int(k) < 0 for k in keys):
        raise ValueError(f"role keys must be >= 0, got {keys}")
    return np.random.SeedSequence(int(root), spawn_key=(ROLES[role], *(int(k) for k in keys)))


def role_seed(root: int, role: str, *keys: int) -> int:
    """The integer seed a trial of ``role`` gets: 63 bits generated by :func:`role_sequence`."""
    state = role_sequence(root, role, *keys).generate_state(1, np.uint64)
    return int(state[0] >> np.uint64(1))


def role_generator(root: int, role: str, *keys: int) -> np.random.Generator:
    """A generator on the role's own seed sequence (for work done in the calling process)."""
    return np.random.default_rng(role_sequence(root, role, *keys))


#: The random streams of one run of seed ``s``, each the named child ``SeedSequence(s, spawn_key=(k,))``
#: (equal to ``SeedSequence(s).spawn(n)[k]``). Fixed forever: changing a number changes every run.
RUN_STREAMS: dict[str, int] = {
    "simulator": 0,     # the sensor noise and the start pose
    "controller": 1,    # the driving controller's own draws (INASY's exploration, RECNA's drift)
    "driver": 2,        # recna record --driver: the student whose path the teacher labels
    "labels": 3,        # the re-sensings behind noise-averaged labels
    "shadow": 4,        # a teacher shadowing the run (recna eval --compare-teacher, trials)
    "probe": 5,         # the choice of reservoir units whose traces are recorded
}


def run_stream(seed: int, name: str) -> np.random.Generator:
    """The generator of stream ``name`` (:data:`RUN_STREAMS`) in the run of ``seed``."""
    if name not in RUN_STREAMS:
        raise KeyError(f"unknown run stream {name!r}; known: {', '.join(RUN_STREAMS)}")
    return np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(RUN_STREAMS[name],)))


def run_generators(seed: int) -> tuple[np.random.Generator, np.random.Generator]:
    """The generators of one run from one seed: (simulator noise, controller)."""
    return run_stream(seed, "simulator"), run_stream(seed, "controller")


def label_generator(seed: int) -> np.random.Generator:
    """The generator of the resensings behind noise-averaged labels in a run of ``seed``
    (its ``"labels"`` stream, :data:`RUN_STREAMS`)."""
    return run_stream(seed, "labels")
