"""Philox4x32-10 against the Random123 known answers; interpreted == compiled."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from sim.jit import compile_function
from sim.rng import normal, philox4x32, uniform_pair

# Random123 kat_vectors (Salmon et al. 2011): counter[4] key[2] -> output[4]
KAT = [
    ((0, 0, 0, 0), (0, 0), (0x6627E8D5, 0xE169C58D, 0xBC57AC4C, 0x9B00DBD8)),
    ((0xFFFFFFFF,) * 4, (0xFFFFFFFF,) * 2, (0x408F276D, 0x41C83B0E, 0xA20BC7C6, 0x6D5451FD)),
    ((0x243F6A88, 0x85A308D3, 0x13198A2E, 0x03707344), (0xA4093822, 0x299F31D0),
     (0xD16CFE09, 0x94FDCCEB, 0x5001E420, 0x24126EA1)),
]


@pytest.mark.parametrize(("counter", "key", "expected"), KAT)
def test_philox_known_answers(counter, key, expected) -> None:
    assert philox4x32(*counter, *key) == expected
    compiled = compile_function(philox4x32)
    assert tuple(int(w) for w in compiled(*counter, *key)) == expected


@given(st.integers(0, 2**63 - 1), st.integers(0, 2**32 - 1), st.integers(0, 2**32 - 1),
       st.integers(0, 2**40))
def test_compiled_draws_equal_interpreted(seed: int, run: int, stream: int, tick: int) -> None:
    assert compile_function(normal)(seed, run, stream, tick) == normal(seed, run, stream, tick)
    u = uniform_pair(seed, run, stream, tick)
    assert compile_function(uniform_pair)(seed, run, stream, tick) == u
    assert all(0.0 < x < 1.0 for x in u)


def test_normal_moments_and_stream_independence() -> None:
    x = np.array([normal(7, 0, 0, t) for t in range(40000)])
    # standard errors: mean 1/sqrt(n) = 0.005, std 1/sqrt(2n) = 0.0035 -> 4-sigma bounds
    assert abs(x.mean()) < 0.02 and abs(x.std() - 1.0) < 0.015
    y = np.array([normal(7, 0, 1, t) for t in range(40000)])
    z = np.array([normal(7, 1, 0, t) for t in range(40000)])
    assert abs(np.corrcoef(x, y)[0, 1]) < 0.02 and abs(np.corrcoef(x, z)[0, 1]) < 0.02
    # tail fraction beyond 3 sigma: 0.27% expected
    assert 0.0018 < np.mean(np.abs(x) > 3.0) < 0.0036
