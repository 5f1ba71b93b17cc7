"""The closed loop flying the trigger in C: :func:`sim.closedloop.flight.fly` and
:func:`~sim.closedloop.flight.fly_globe` with :data:`sim.closedloop.onboard_c.C_ONBOARD`
in place of the reference trigger, the same code rebound (:func:`sim.jit.rebound`),
compiled only (:mod:`sim.closedloop.onboard_c`)."""

from __future__ import annotations

from collections.abc import Callable

from sim.closedloop.flight import fly, fly_globe, fly_rotating
from sim.closedloop.globe import GLOBE
from sim.closedloop.loop import FlightOutcome, specialise
from sim.closedloop.onboard_c import C_ONBOARD, c_onboard_computer, load_c_library
from sim.closedloop.threedof import THREE_DOF
from sim.jit import compile_function, rebound

#: The closed loop with the 3-DOF plant and the C trigger.
fly_three_dof_c = specialise("fly_three_dof_c", THREE_DOF, C_ONBOARD)
#: The closed loop with the rotating-planet plant and the C trigger.
fly_globe_loop_c = specialise("fly_globe_c_loop", GLOBE, C_ONBOARD)

#: :func:`sim.closedloop.flight.fly` with the C trigger.
fly_c = rebound(fly, "fly_c", {"fly_three_dof": fly_three_dof_c,
                               "onboard_computer": c_onboard_computer})
#: :func:`sim.closedloop.flight.fly_rotating` with the C trigger.
fly_rotating_c = rebound(fly_rotating, "fly_rotating_c", {"fly_globe_loop": fly_globe_loop_c,
                                                          "onboard_computer": c_onboard_computer})
#: :func:`sim.closedloop.flight.fly_globe` with the C trigger.
fly_globe_c = rebound(fly_globe, "fly_globe_c", {"fly_rotating": fly_rotating_c})


def compiled_fly_c() -> Callable[..., FlightOutcome]:
    """:func:`fly_c` compiled (the C library loaded for numba's linker first)."""
    load_c_library()
    return compile_function(fly_c)


def compiled_fly_globe_c() -> Callable[..., FlightOutcome]:
    """:func:`fly_globe_c` compiled."""
    load_c_library()
    return compile_function(fly_globe_c)
