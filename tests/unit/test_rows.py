"""Flat plant data: setups as float64/int64 rows and back, blocks as structure-of-arrays."""

from __future__ import annotations

import math
from enum import IntEnum
from typing import NamedTuple

import numpy as np
import pytest

from flightsw.parameters import FilterKind
from sim.campaign.kernel import SETUP_LAYOUT, SPAN_COLUMNS, pack_block, unpack_setup
from sim.closedloop.flight import prepare
from sim.closedloop.scenario import available_scenarios, load_scenario
from sim.jit import compile_function
from sim.rows import RowLayout

SCENARIOS = sorted(available_scenarios())


class Color(IntEnum):
    RED = 2
    BLUE = 7


class Inner(NamedTuple):
    a: float
    flag: bool
    pair: tuple[int, float]


class Outer(NamedTuple):
    x: float
    inner: Inner
    color: Color
    n: int


def test_layout_follows_annotations_not_runtime_types() -> None:
    layout = RowLayout(Outer)
    assert (layout.n_real, layout.n_int) == (3, 4)  # x, a, pair[1] | flag, pair[0], color, n
    # an int held by a float field still goes to the float row
    reals, ints = layout.pack(Outer(1, Inner(2.5, True, (3, 4)), Color.BLUE, -5))
    assert reals == [1.0, 2.5, 4.0] and ints == [1, 3, 7, -5]
    back = layout.unpack(np.array(reals), np.array(ints, dtype=np.int64))
    assert back == Outer(1.0, Inner(2.5, True, (3, 4.0)), Color.BLUE, -5)
    assert type(back.color) is Color and bool(back.inner.flag) is True


def test_layout_refuses_what_a_row_cannot_hold() -> None:
    class WithArray(NamedTuple):
        values: np.ndarray

    class Open(NamedTuple):
        values: tuple[float, ...]

    for cls in (WithArray, Open):
        with pytest.raises(TypeError, match="row"):
            RowLayout(cls)


@pytest.mark.parametrize("name", SCENARIOS)
def test_every_scenario_setup_round_trips_exactly(name: str) -> None:
    setup = prepare(load_scenario(name)).setup
    reals, ints = SETUP_LAYOUT.pack_many([setup])
    back = SETUP_LAYOUT.unpack(reals[0], ints[0])
    assert back == setup
    assert type(back.fsw.filter_kind) is FilterKind


def test_compiled_unpack_equals_interpreted() -> None:
    s = load_scenario("F6")
    setup = prepare(s).setup
    reals, ints = SETUP_LAYOUT.pack_many([setup])
    compiled = compile_function(unpack_setup)
    got = compiled(reals[0], ints[0])
    assert tuple(got.plant) == tuple(setup.plant)
    assert got.imu == setup.imu and got.options == setup.options
    assert int(got.fsw.filter_kind) == int(setup.fsw.filter_kind)
    assert int(got.fsw.backup_kind) == int(setup.fsw.backup_kind)
    assert tuple(got.fsw) == tuple(setup.fsw)


def test_seed_above_two_to_the_53_survives() -> None:
    s = load_scenario("nominal")
    big = 2**62 + 1  # not representable in float64: must ride in the int row
    setup = prepare(s).setup
    setup = setup._replace(options=setup.options._replace(seed=big))
    reals, ints = SETUP_LAYOUT.pack_many([setup])
    assert SETUP_LAYOUT.unpack(reals[0], ints[0]).options.seed == big


def test_block_shares_equal_tables_and_spans_each_run() -> None:
    flights = [prepare(load_scenario(n)) for n in ("nominal", "F5", "nominal", "F8_g_troposphere")]
    block = pack_block(flights)
    assert block.reals.shape == (4, SETUP_LAYOUT.n_real)
    assert block.spans.shape == (4, len(SPAN_COLUMNS))
    # nominal and F5 fly the same atmosphere and vehicle: one copy of their tables
    assert block.tables.size < sum(f.tables.size for f in flights)
    for f, sp in zip(flights, block.spans, strict=True):
        assert np.array_equal(block.tables[sp[0]:sp[1]], f.tables)
        assert np.array_equal(block.faults[sp[2]:sp[3]], f.imu_faults)
        assert np.array_equal(block.commands[sp[4]:sp[5]], f.commands)
    assert math.isfinite(float(block.tables.sum()))
