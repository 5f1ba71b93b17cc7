"""The interpreted step and its numba-compiled form give bit-identical results
over 200 random runs (all filter kinds, invalid and saturated samples, commands)."""

from __future__ import annotations

import math

import numpy as np
from fswkit import small_params

from flightsw import (
    Command,
    CommandId,
    Inputs,
    handle_command,
    initial_state,
    step,
)
from sim.jit import compile_function

KINDS = [("none", 1), ("boxcar", 5), ("median", 5), ("median", 4), ("first_order", 1)]


def random_inputs(rng: np.random.Generator, n: int) -> list[Inputs]:
    t = np.arange(n)
    base = 150.0 * np.exp(-(((t - n / 3) / (n / 8)) ** 2))
    out = []
    for k in range(n):
        vals = base[k] + rng.normal(0.0, 3.0, 3)
        vals[rng.random(3) < 0.03] = math.nan
        vals[rng.random(3) < 0.02] = rng.choice([-4000.0, 4000.0])
        valid = tuple(bool(v) for v in rng.random(3) > 0.03)
        sat = tuple(bool(v) for v in rng.random(3) < 0.02)
        out.append(Inputs(k, tuple(float(v) for v in vals), valid, sat))
    return out


def fly(step_fn, cmd_fn, params, inputs, commands) -> list:
    s = initial_state(params)
    trace = []
    for i in inputs:
        for tick, cmd in commands:
            if tick == i.tick:
                s, r = cmd_fn(s, Command(tick, int(cmd)), params)
                trace.append(repr(r))
        s, o = step_fn(s, i, params)
        trace.append(repr((s, o)))
    return trace


def test_compiled_step_is_bit_identical_over_200_runs() -> None:
    cstep = compile_function(step)
    ccmd = compile_function(handle_command)
    rng = np.random.default_rng(20261213)
    for run in range(200):
        kind = KINDS[run % len(KINDS)]
        params = small_params(filter_kind=kind[0], filter_length=kind[1],
                              backup_delay_s=float(rng.uniform(2.0, 20.0)),
                              arm_timeout_s=float(rng.uniform(5.0, 30.0)))
        inputs = random_inputs(rng, 150)
        commands = [(int(rng.integers(0, 10)), CommandId.ARM)]
        if run % 7 == 0:
            commands.append((int(rng.integers(20, 140)), CommandId.INHIBIT))
        if run % 11 == 0:
            commands.append((int(rng.integers(20, 140)), CommandId.FORCE_DEPLOY))
        a = fly(step, handle_command, params, inputs, commands)
        b = fly(cstep, ccmd, params, inputs, commands)
        assert a == b, f"run {run} differs"
