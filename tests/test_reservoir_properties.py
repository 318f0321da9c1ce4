"""Property-based checks of the reservoir (hypothesis): random small configurations."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from reservoir import ESN
from reservoir.init import pool_sizes

fractions = st.lists(st.floats(0.05, 1.0), min_size=1, max_size=4)
leaks = st.floats(0.01, 1.0)


@settings(max_examples=60, deadline=None)
@given(weights=fractions, size=st.integers(4, 500))
def test_pool_sizes_add_up_and_follow_the_fractions(weights, size):
    total = sum(weights)
    pools = tuple((w / total, 1.0) for w in weights)
    sizes = pool_sizes(pools, size)
    assert sum(sizes) == size and all(n >= 0 for n in sizes)
    for n, (fraction, _) in zip(sizes, pools):
        assert abs(n - fraction * size) <= 1.0


@settings(max_examples=25, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), form=st.sampled_from(["paper", "common"]),
       leak_rates=st.lists(leaks, min_size=1, max_size=3), size=st.integers(3, 25),
       input_dim=st.integers(1, 6), steps=st.integers(1, 40), bias=st.floats(0.0, 1.0))
def test_closed_loop_matches_the_equations(seed, form, leak_rates, size, input_dim, steps, bias):
    pools = tuple((1.0 / len(leak_rates), a) for a in leak_rates)
    if len(pools) > size:
        return
    esn = ESN(input_dim=input_dim, size=size, pools=pools, form=form, dtype="float64",
              bias_scaling=bias, spectral_radius=0.9, seed=seed)
    rng = np.random.default_rng(seed)
    U = rng.uniform(-1, 1, (steps + 5, input_dim))
    esn.fit(U, rng.standard_normal(steps + 5), washout=2, state_noise=0.0)
    a, x = esn.leak, np.zeros(size)
    esn.reset()
    for u in U:
        if form == "paper":
            x = np.tanh((1 - a) * x + a * (esn.W @ x + esn.W_in @ u + esn.b))
        else:
            x = (1 - a) * x + a * np.tanh(esn.W @ x + esn.W_in @ u + esn.b)
        y = esn.step(u)
        np.testing.assert_allclose(esn.state, x, atol=1e-12)
        assert abs(y - (esn.W_out[0] @ x + esn.b_out[0])) < 1e-9 * (1 + np.abs(esn.W_out).sum())
