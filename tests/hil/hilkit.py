"""Helpers for the HIL tests: messages through the wire, a flight computer in a thread."""

from __future__ import annotations

import threading
from typing import Any

from flightsw.parameters import PARAMETERS_BY_ID
from hil.fc_process import FcOptions, run_flight_computer
from hil.flight_computer import FlightComputer, param_type
from hil.links import open_link
from hil.mavlink import MAV, UPDATED_XACC, Codec


def wire(msg: Any, system: int = 200, component: int = 1, key: bytes | None = None) -> Any:
    """``msg`` as the far end receives it (packed by ``system``/``component``, decoded)."""
    return Codec(system, component).decode(bytearray(Codec(system, component, key).pack(msg)))


def sensor(time_usec: int, x: float, channel: int, valid: bool = True) -> Any:
    """A decoded HIL_SENSOR frame."""
    return wire(MAV.MAVLink_hil_sensor_message(time_usec, x, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0,
                                               UPDATED_XACC if valid else 0, channel))


def command(cmd: int, p1: float, target: tuple[int, int] = (1, 161), confirmation: int = 0,
            system: int = 255) -> Any:
    """A decoded COMMAND_LONG from ``system``."""
    return wire(MAV.MAVLink_command_long_message(target[0], target[1], cmd, confirmation, p1,
                                                 0, 0, 0, 0, 0, 0), system=system)


def arm() -> Any:
    """ARM addressed to the default flight computer."""
    return command(MAV.MAV_CMD_COMPONENT_ARM_DISARM, 1.0)


def param_set(pid: bytes, value: float, target: tuple[int, int] = (1, 161),
              kind: int | None = None, system: int = 255) -> Any:
    """A decoded PARAM_SET from the ground, of the parameter's own wire type unless
    ``kind`` says otherwise (REAL32 for an unknown id)."""
    if kind is None:
        p = PARAMETERS_BY_ID.get(pid.decode())
        kind = param_type(p) if p is not None else MAV.MAV_PARAM_TYPE_REAL32
    return wire(MAV.MAVLink_param_set_message(*target, pid, value, kind), system=system)


def of_type(out: list[tuple[str, Any]], kind: str) -> list[Any]:
    """The messages of one type in a core's output."""
    return [m for _, m in out if m.get_type() == kind]


class Stop:
    """A stop flag for :func:`run_flight_computer`."""

    requested = False


class FcThread:
    """A flight-computer process loop in a thread (no signals), on loopback UDP."""

    def __init__(self, values: dict[str, Any] | None = None, key: bytes | None = None,
                 tlog: Any = None, real_time: bool = False,
                 link: str = "udpin:127.0.0.1:0") -> None:
        self.core = FlightComputer(values or {}, lockstep=not real_time)
        self.sim_link = open_link(link)
        self.gcs_link = open_link("udpin:127.0.0.1:0")  # nobody listens: sends are dropped
        self.port = self.sim_link.local_port()
        self.stop = Stop()
        self.report: dict[str, Any] | None = None
        opts = FcOptions(signing_key=key, real_time=real_time)

        def serve() -> None:
            self.report = run_flight_computer(self.core, self.sim_link, self.gcs_link, opts,
                                              tlog, self.stop)

        self.thread = threading.Thread(target=serve, daemon=True)
        self.thread.start()

    def close(self) -> dict[str, Any]:
        """Stop, join, close the links; the report."""
        self.stop.requested = True
        self.thread.join(timeout=10)
        self.sim_link.close()
        self.gcs_link.close()
        assert self.report is not None
        return self.report


def text_of(out: list[tuple[str, Any]]) -> str:
    """Every STATUSTEXT chunk in a core's output, joined."""
    parts = []
    for m in of_type(out, "STATUSTEXT"):
        t = m.text
        parts.append(t.decode("ascii", "replace") if isinstance(t, bytes) else str(t))
    return "".join(parts)
