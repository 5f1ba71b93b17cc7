"""The trigger in C (``flightsw/c``): its build, and the reference's API over it.

:data:`CORE_C` flies the C unit with the reference's calling shapes (the same
:class:`flightsw.trigger.Inputs`, :class:`~flightsw.trigger.Outputs`,
:class:`~flightsw.trigger.Telemetry` records), so every host of the trigger
(``chute fsw``, ``chute run``, the SIL flight computer, the campaign kernel) can
fly either core and a test can compare them bit for bit::

    core = core_named("c")
    state = core.initial_state(params)
    state, out = core.step(state, inputs, params)

The unit is compiled with the system C compiler (``$CC``, default ``cc``) with
:data:`FLAGS` into ``$CHUTE_C_DIR`` (default ``~/.cache/chute/c``), one file per
digest of the sources, flags and compiler, so an edited source is rebuilt and an
installed wheel builds its own on first use. ``make install`` builds it
(``python -m sim.ccore build``), so a compiler problem shows at install time.

Variants (:func:`build`): ``release`` (the shared library the hosts load),
``sanitize`` (the test driver ``flightsw/c/driver.c`` with AddressSanitizer and
UndefinedBehaviorSanitizer) and ``driver`` (the driver as released, for timing and
mutants). :func:`coverage` runs a gcov build of the driver over a stream and reports the
unit's branch coverage; :func:`stack_bound` is its worst-case stack from the compiler's
own per-function stack usage and call graph.
"""

from __future__ import annotations

import ctypes
import hashlib
import importlib.resources
import os
import shutil
import subprocess
import sys
import tempfile
from collections.abc import Callable, Sequence
from functools import cache
from pathlib import Path
from typing import Any, NamedTuple

from flightsw.parameters import PARAMETERS, Params
from flightsw.trigger import (
    ChannelHealth,
    Command,
    CommandResponse,
    CommandResult,
    DeployReason,
    Inputs,
    Mode,
    Outputs,
    Readout,
    State,
    Summary,
    Telemetry,
    handle_command,
    initial_state,
    readout_of,
    step,
    summary_of,
    telemetry,
)

#: The sources of the unit (under ``flightsw/c``) and the header that is its contract.
UNIT_SOURCES = ("trigger.c", "trigger_params.c")
HEADERS = ("trigger.h", "trigger_table.h")
DRIVER = "driver.c"
#: The flags the unit must build with, warning-free (issue 32); ``-ffp-contract=off``
#: keeps the compiler from fusing a multiply and an add (a fused one rounds once, the
#: reference twice, and the two would differ in the last bit).
FLAGS = ("-std=c99", "-Wall", "-Wextra", "-Werror", "-pedantic", "-O2", "-ffp-contract=off")
VARIANT_FLAGS = {
    "release": ("-fPIC", "-shared"),
    "driver": (),
    "sanitize": ("-O1", "-g", "-fno-omit-frame-pointer", "-fsanitize=address,undefined",
                 "-fno-sanitize-recover=all"),
}
#: gcov's instrumentation (:func:`coverage`, built in a directory of its own: gcov reads
#: the notes files the compile leaves beside its objects).
COVERAGE_FLAGS = ("-O0", "--coverage")


class BuildError(RuntimeError):
    """The C unit could not be compiled: the compiler's own words, and the command."""


def source_dir() -> Path:
    """``flightsw/c`` (in the checkout or the installed package)."""
    return Path(str(importlib.resources.files("flightsw") / "c"))


def compiler() -> str:
    """The C compiler: ``$CC``, else ``cc``."""
    return os.environ.get("CC") or "cc"


def build_dir() -> Path:
    """``$CHUTE_C_DIR``, default ``~/.cache/chute/c``."""
    root = os.environ.get("CHUTE_C_DIR") or os.path.join(
        os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache"),
        "chute", "c")
    return Path(root)


def _compiler_version(cc: str) -> str:
    try:
        return subprocess.run([cc, "--version"], capture_output=True, text=True,
                              check=False).stdout
    except OSError as exc:
        raise BuildError(f"no C compiler {cc!r} ({exc.strerror}): the C core needs one; set "
                         "CC or install cc (Debian: apt-get install gcc)") from exc


def build_command(variant: str, sources: Sequence[Path], out: Path,
                  extra: Sequence[str] = ()) -> list[str]:
    """The compiler command of a variant."""
    tail = ["-lm"]
    return [compiler(), *FLAGS, *VARIANT_FLAGS[variant], *extra, "-I", str(source_dir()),
            *map(str, sources), "-o", str(out), *tail]


def build(variant: str = "release", directory: Path | None = None,
          replace: dict[str, str] | None = None) -> Path:
    """Compile a variant (cached by the digest of its inputs) and return its path.

    Parameters
    ----------
    variant : str
        One of :data:`VARIANT_FLAGS`.
    directory : Path, optional
        Where to put it (default :func:`build_dir`).
    replace : dict, optional
        ``{file name: text}`` compiled in place of the shipped source of that name (a
        mutant, :mod:`tools.c_mutation`).

    Raises
    ------
    BuildError
        The compiler is missing or refused the unit (its messages included).
    """
    if variant not in VARIANT_FLAGS:
        raise ValueError(f"no C build variant {variant!r}: one of {sorted(VARIANT_FLAGS)}")
    replace = replace or {}
    names = [*UNIT_SOURCES, *([] if variant == "release" else [DRIVER])]
    texts = {n: replace.get(n) or (source_dir() / n).read_text() for n in [*names, *HEADERS]}
    cc = compiler()
    h = hashlib.sha256()
    for n in sorted(texts):
        h.update(n.encode() + b"\0" + texts[n].encode() + b"\0")
    h.update(" ".join([*FLAGS, *VARIANT_FLAGS[variant]]).encode())
    h.update(_compiler_version(cc).encode())
    suffix = ".so" if variant == "release" else ""
    target_dir = directory or build_dir()
    out = target_dir / f"trigger-{variant}-{h.hexdigest()[:16]}{suffix}"
    if out.exists():
        return out
    target_dir.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(prefix="chute-c-") as tmp:
        work = Path(tmp)
        for n, text in texts.items():
            (work / n).write_text(text)
        partial = work / out.name
        cmd = build_command(variant, [work / n for n in names], partial, ["-I", str(work)])
        # -I of the work directory first: a replaced header is the one included
        cmd = [cmd[0], "-I", str(work), *cmd[1:]]
        done = subprocess.run(cmd, capture_output=True, text=True, check=False, cwd=work)
        if done.returncode != 0:
            raise BuildError(f"the C trigger did not compile ({' '.join(cmd)}):\n"
                             f"{done.stderr.strip()}")
        if done.stderr.strip():  # -Werror makes a warning fail; anything left is a note
            raise BuildError(f"the C trigger compiled with messages:\n{done.stderr.strip()}")
        # written beside, then renamed: a reader never sees half a library
        staged = target_dir / f".{out.name}.{os.getpid()}"
        shutil.copy2(partial, staged)
        os.replace(staged, out)
    return out


# ---- the structures (trigger.h), checked against the unit's own sizes --------------

_I32, _I64, _U32, _U64 = ctypes.c_int32, ctypes.c_int64, ctypes.c_uint32, ctypes.c_uint64
_F64, _BOOL = ctypes.c_double, ctypes.c_bool
_N = 3
_RING = 16


class CParams(ctypes.Structure):
    """``trigger_params_t``: :class:`flightsw.parameters.Params`, field for field."""

    _fields_ = [(name, _I64 if name.endswith("_ticks") else
                 _I32 if name in ("n_channels", "filter_kind", "filter_length", "deploy_vote_m",
                                  "deploy_vote_n", "backup_kind") else _F64)
                for name in Params._fields]


class CInputs(ctypes.Structure):
    """``trigger_inputs_t``."""

    _fields_ = [("tick", _I64), ("accel_mps2", _F64 * _N), ("valid", _BOOL * _N),
                ("saturated", _BOOL * _N)]


class COutputs(ctypes.Structure):
    """``trigger_outputs_t``."""

    _fields_ = [("deploy", _BOOL), ("deploy_reason", _I32), ("mode", _I32), ("events", _U64)]


class CCommand(ctypes.Structure):
    """``trigger_command_t``."""

    _fields_ = [("tick", _I64), ("command", _I32)]


class CResponse(ctypes.Structure):
    """``trigger_response_t``."""

    _fields_ = [("command", _I32), ("accepted", _BOOL), ("result", _I32), ("events", _U64)]


class CChannels(ctypes.Structure):
    """``trigger_channels_t``."""

    _fields_ = [("last_mps2", _F64 * _N), ("same_ticks", _I64 * _N),
                ("disagree_ticks", _I64 * _N), ("in_service", _BOOL * _N),
                ("stale", _BOOL * _N), ("health", _I32 * _N), ("invalid_count", _I64 * _N),
                ("pair_disagree_ticks", _I64)]


class CQuality(ctypes.Structure):
    """``trigger_quality_t``."""

    _fields_ = [("raw_mps2", _F64), ("sample_ok", _BOOL), ("saturated", _BOOL),
                ("last_ok_tick", _I64), ("last_data_tick", _I64), ("invalid_samples", _I64),
                ("saturated_samples", _I64)]


class CFilter(ctypes.Structure):
    """``trigger_filter_t``."""

    _fields_ = [("filtered_mps2", _F64), ("buf", _F64 * _RING), ("pos", _I64), ("count", _I64)]


class CPeak(ctypes.Structure):
    """``trigger_peak_t``."""

    _fields_ = [("buf", _F64 * _RING), ("pos", _I64), ("count", _I64),
                ("held_peak_mps2", _F64), ("peak_tick", _I64), ("sat_floor_mps2", _F64),
                ("sat_run", _I64), ("sat_run_min_mps2", _F64), ("entry_level_mps2", _F64),
                ("rise_seen", _BOOL), ("excursion_count", _I64), ("velocity_loss_mps", _F64),
                ("peak_velocity_loss_mps", _F64), ("spikes_rejected", _I64)]


class CLogic(ctypes.Structure):
    """``trigger_logic_t``."""

    _fields_ = [("onset_count", _I64), ("sign_count", _I64), ("fall_count", _I64),
                ("vote_bits", _U32)]


class CState(ctypes.Structure):
    """``trigger_state_t``: :class:`flightsw.trigger.State`, record for record."""

    _fields_ = [("mode", _I32), ("tick", _I64), ("inhibited", _BOOL), ("deploy_reason", _I32),
                ("deploy_tick", _I64), ("arm_tick", _I64), ("entry_tick", _I64),
                ("faults", _U32), ("frames_rejected", _I64), ("channels", CChannels),
                ("quality", CQuality), ("filter", CFilter), ("peak", CPeak),
                ("logic", CLogic)]


class CTelemetry(ctypes.Structure):
    """``trigger_telemetry_t``."""

    _fields_ = [(name, _I32 * _N if name == "channel_health" else
                 _F64 if name.endswith(("_mps2", "_mps")) or name == "ratio" else
                 _BOOL if name in ("deploy", "inhibited") else
                 _I32 if name in ("mode", "deploy_reason", "vote_count",
                                  "channels_in_service") else
                 _U32 if name == "faults" else _I64)
                for name in Telemetry._fields]


#: ``trigger_sizeof``'s codes of the structures.
STRUCTURES = (CState, CParams, CInputs, COutputs, CCommand, CResponse, CTelemetry)


def _library_at(path: Path) -> ctypes.CDLL:
    lib = ctypes.CDLL(str(path))
    ptr = ctypes.POINTER
    lib.trigger_init.argtypes = [ptr(CState), ptr(CParams)]
    lib.trigger_init.restype = None
    lib.trigger_step.argtypes = [ptr(CState), ptr(CInputs), ptr(CParams), ptr(COutputs)]
    lib.trigger_step.restype = _I32
    lib.trigger_command.argtypes = [ptr(CState), ptr(CCommand), ptr(CParams), ptr(CResponse)]
    lib.trigger_command.restype = _I32
    lib.trigger_telemetry.argtypes = [ptr(CState), ptr(CParams), ptr(CTelemetry)]
    lib.trigger_telemetry.restype = None
    lib.trigger_sizeof.argtypes = [_I32]
    lib.trigger_sizeof.restype = _I32
    lib.trigger_fault_bit.argtypes = [_I32]
    lib.trigger_fault_bit.restype = _U32
    lib.trigger_params_compile.argtypes = [ptr(_F64), ptr(CParams), ptr(_U64)]
    lib.trigger_params_compile.restype = _I32
    lib.trigger_step_values.argtypes = [ptr(CState), ptr(CParams), _I64, _F64, _F64, _F64,
                                        _U32, ptr(_I64)]
    lib.trigger_step_values.restype = _I32
    lib.trigger_telemetry_values.argtypes = [ptr(CState), ptr(CParams), ptr(_F64)]
    lib.trigger_telemetry_values.restype = None
    wrong = [f"{s.__name__}: {ctypes.sizeof(s)} bytes here, {lib.trigger_sizeof(i)} in C"
             for i, s in enumerate(STRUCTURES) if ctypes.sizeof(s) != lib.trigger_sizeof(i)]
    if wrong:
        raise BuildError("sim.ccore's structures do not match trigger.h: " + "; ".join(wrong))
    return lib


@cache
def library() -> ctypes.CDLL:
    """The release library, built if needed, loaded once per process."""
    return _library_at(build("release"))


# ---- the reference's API over the C unit --------------------------------------------


class Core(NamedTuple):
    """A trigger implementation as the hosts call it (:mod:`flightsw.trigger`'s shapes)."""

    name: str
    initial_state: Callable[[Params], Any]
    step: Callable[[Any, Inputs, Params], tuple[Any, Outputs]]
    handle_command: Callable[[Any, Command, Params], tuple[Any, CommandResponse]]
    telemetry: Callable[[Any, Params], Telemetry]
    readout: Callable[[Any, Params], Readout]
    summary: Callable[[Any, Params], Summary]


_PARAMS: dict[Params, CParams] = {}


def c_params(params: Params) -> CParams:
    """The C structure of compiled parameters (cached per :class:`Params`)."""
    got = _PARAMS.get(params)
    if got is None:
        got = CParams(*[float(v) if t is _F64 else int(v)
                        for v, (_, t) in zip(params, CParams._fields_, strict=True)])
        if len(_PARAMS) > 256:
            _PARAMS.clear()
        _PARAMS[params] = got
    return got


def _copy(state: CState) -> CState:
    return CState.from_buffer_copy(state)


def c_initial_state(params: Params) -> CState:
    """``trigger_init``."""
    state = CState()
    library().trigger_init(ctypes.byref(state), ctypes.byref(c_params(params)))
    return state


def _check(status: int, what: str) -> None:
    if status != 0:
        raise RuntimeError(f"flightsw/c: {what} returned {status} (a transition not in the "
                           "table)")


_OUT4 = _I64 * 4
#: ``TRIGGER_N_TELEMETRY_VALUES``: the frame's fields, channel_health as three.
TELEMETRY_VALUES = len(Telemetry._fields) + 2
_TEL = _F64 * TELEMETRY_VALUES


def c_step(state: CState, inputs: Inputs, params: Params) -> tuple[CState, Outputs]:
    """``trigger_step`` on a copy of ``state`` (the reference's pure shape), through the
    flat call (scalars: a structure of arrays costs more to build here than the step)."""
    new = _copy(state)
    a0, a1, a2 = inputs.accel_mps2
    v, s = inputs.valid, inputs.saturated
    flags = ((1 if v[0] else 0) | (2 if v[1] else 0) | (4 if v[2] else 0)
             | (8 if s[0] else 0) | (16 if s[1] else 0) | (32 if s[2] else 0))
    out = _OUT4()
    _check(library().trigger_step_values(ctypes.byref(new), ctypes.byref(c_params(params)),
                                         inputs.tick, a0, a1, a2, flags, out),
           "trigger_step")
    deploy, reason, mode, events = out[:]
    return new, Outputs(deploy != 0, _REASONS[reason], _MODES[mode], events)


def c_handle_command(state: CState, command: Command,
                     params: Params) -> tuple[CState, CommandResponse]:
    """``trigger_command`` on a copy of ``state``."""
    new = _copy(state)
    resp = CResponse()
    _check(library().trigger_command(ctypes.byref(new),
                                     ctypes.byref(CCommand(command.tick, command.command)),
                                     ctypes.byref(c_params(params)), ctypes.byref(resp)),
           "trigger_command")
    return new, CommandResponse(resp.command, resp.accepted, CommandResult(resp.result),
                                resp.events)


def telemetry_from_values(t: Any) -> Telemetry:
    """The :class:`Telemetry` of ``trigger_telemetry_values``' row (its field order; the
    health codes as ints). Numba-compatible: the compiled closed loop's C computer
    reads its frames with it too."""
    return Telemetry(
        int(t[0]), int(t[1]), t[2] != 0.0, int(t[3]), t[4] != 0.0, t[5], t[6], t[7],
        int(t[8]), t[9], t[10], int(t[11]), int(t[12]), int(t[13]),
        (int(t[14]), int(t[15]), int(t[16])), int(t[17]), int(t[18]), int(t[19]), int(t[20]),
        int(t[21]), int(t[22]), int(t[23]), t[24], int(t[25]))


# code -> member, looked up per call (an IntEnum's own lookup costs more than the step)
_HEALTH = {h.value: h for h in ChannelHealth}
_MODES = {m.value: m for m in Mode}
_REASONS = {r.value: r for r in DeployReason}


def c_telemetry(state: CState, params: Params) -> Telemetry:
    """``trigger_telemetry`` as the reference's :class:`Telemetry` (the flat call)."""
    values = _TEL()
    library().trigger_telemetry_values(ctypes.byref(state), ctypes.byref(c_params(params)),
                                       values)
    tel = telemetry_from_values(values[:])
    # channel health as the reference's members, not bare codes: equal either way, but an
    # event's text formats the tuple, and the reference's shows its members' reprs
    h0, h1, h2 = tel.channel_health
    return tel._replace(channel_health=(_HEALTH[h0], _HEALTH[h1], _HEALTH[h2]))


def c_readout(state: CState, params: Params) -> Readout:
    """The readout of a C state (:func:`flightsw.trigger.readout_of` its telemetry)."""
    return readout_of(c_telemetry(state, params))


def c_summary(state: CState, params: Params) -> Summary:
    """The summary of a C state (:func:`flightsw.trigger.summary_of` its telemetry)."""
    return summary_of(c_telemetry(state, params))


def state_values(state: State | CState) -> list[float | int | bool]:
    """Every field of a state, flattened in the reference's order (``State`` and its
    records; ``CState`` and its structures): what the differential test compares."""
    out: list[float | int | bool] = []

    def walk(x: Any) -> None:
        if isinstance(x, ctypes.Structure):
            for name, _ in x._fields_:
                walk(getattr(x, name))
        elif isinstance(x, ctypes.Array):
            for v in x:
                walk(v)
        elif isinstance(x, tuple):
            for v in x:
                walk(v)
        else:
            out.append(x)
    walk(state)
    return out


def state_names(state: State) -> list[str]:
    """The dotted field name of each value of :func:`state_values` (a reference state)."""
    names: list[str] = []

    def walk(x: Any, prefix: str) -> None:
        if hasattr(x, "_fields"):
            for f in x._fields:
                walk(getattr(x, f), f"{prefix}{f}.")
        elif isinstance(x, tuple):
            for i, v in enumerate(x):
                walk(v, f"{prefix[:-1]}[{i}].")
        else:
            names.append(prefix[:-1])
    walk(state, "")
    return names


#: The reference (interpreted Python).
CORE_PYTHON = Core("python", initial_state, step, handle_command, telemetry,
                   lambda s, p: readout_of(telemetry(s, p)),
                   lambda s, p: summary_of(telemetry(s, p)))
#: The C unit.
CORE_C = Core("c", c_initial_state, c_step, c_handle_command, c_telemetry, c_readout,
              c_summary)
CORES = {"python": CORE_PYTHON, "c": CORE_C}


def core_named(name: str) -> Core:
    """The core called ``name`` (``"python"`` or ``"c"``); the C one is built and loaded
    here, so a missing compiler fails now, not mid-flight."""
    if name not in CORES:
        raise ValueError(f"no trigger core {name!r}: one of {sorted(CORES)}")
    if name == "c":
        library()
    return CORES[name]


# ---- the parameter table in C, generated from the reference's --------------------


def table_header() -> str:
    """``flightsw/c/trigger_table.h``: :data:`flightsw.parameters.PARAMETERS` as C rows and
    an index per parameter (``python -m sim.ccore table`` writes it; a test checks it)."""
    lines = [
        "/* Generated by `python -m sim.ccore table` from flightsw/parameters.py's PARAMETERS:",
        " * do not edit (tests/differential/test_c_parameters.py checks it is current). */",
        "#ifndef CHUTE_TRIGGER_TABLE_H",
        "#define CHUTE_TRIGGER_TABLE_H",
        "",
        "/* Row of each parameter in TRIGGER_PARAMETERS and in trigger_params_compile's raw",
        " * values (a choice's raw value is its index in the reference's choices). */",
        "enum {",
    ]
    lines += [f"    TRIGGER_P_{p.name.upper()} = {i}," for i, p in enumerate(PARAMETERS)]
    lines += ["};", "", "/* number, param_id, minimum, maximum, default, open_minimum, "
              "open_maximum, whole */", "#define TRIGGER_PARAMETER_ROWS \\"]
    rows = []
    for p in PARAMETERS:
        if p.kind == "choice":
            lo, hi, default = 0.0, float(len(p.choices) - 1), float(p.choices.index(p.default))
        else:
            lo, hi, default = float(p.minimum), float(p.maximum), float(p.default)
        flags = ", ".join("true" if f else "false" for f in
                          (p.open_minimum, p.open_maximum, p.kind != "float"))
        rows.append(f"    {{{p.number}, \"{p.param_id}\", {lo!r}, {hi!r}, {default!r}, "
                    f"{flags}}}")
    lines += [", \\\n".join(rows), "", "#endif", ""]
    return "\n".join(lines)


def raw_values(values: dict[str, Any]) -> list[float]:
    """Parameter values by name as ``trigger_params_compile``'s raw row (defaults for the
    rest; a choice as its index)."""
    out = []
    for p in PARAMETERS:
        v = values.get(p.name, p.default)
        out.append(float(p.choices.index(v)) if p.kind == "choice" else float(v))
    return out


def c_build_params(values: dict[str, Any]) -> CParams | None:
    """``trigger_params_compile`` of parameter values by name (None: refused)."""
    raw = (_F64 * len(PARAMETERS))(*raw_values(values))
    out = CParams()
    bad = _U64()
    status = library().trigger_params_compile(raw, ctypes.byref(out), ctypes.byref(bad))
    return out if status == 0 else None


class Coverage(NamedTuple):
    """gcov's summary of one file of the unit (percentages, and the counts)."""

    file: str
    lines_percent: float
    lines: int
    branches_percent: float
    branches: int
    taken_percent: float
    not_taken: tuple[str, ...]


def coverage(stream: bytes, directory: Path) -> tuple[list[Coverage], bytes]:
    """Branch coverage of the unit by a driver run over an encoded stream.

    The driver is compiled with :data:`COVERAGE_FLAGS` in ``directory``, run on
    ``stream`` there, and ``gcov -b -c`` reads the counts.

    Returns
    -------
    (list of Coverage, bytes)
        Per unit source, and the driver's output (its rows: the caller checks them
        against the reference, so the coverage counted is of a run that was right).
    """
    directory.mkdir(parents=True, exist_ok=True)
    for n in [*UNIT_SOURCES, DRIVER, *HEADERS]:
        shutil.copy2(source_dir() / n, directory / n)
    exe = directory / "driver-coverage"
    # one object per source, so each has its own notes file (trigger.gcno) for gcov
    objects = [f"{Path(n).stem}.o" for n in [*UNIT_SOURCES, DRIVER]]
    commands = [[compiler(), *FLAGS, *COVERAGE_FLAGS, "-I", str(directory), "-c", n, "-o", o]
                for n, o in zip([*UNIT_SOURCES, DRIVER], objects, strict=True)]
    commands.append([compiler(), *COVERAGE_FLAGS, *objects, "-o", str(exe), "-lm"])
    for cmd in commands:
        done = subprocess.run(cmd, capture_output=True, text=True, cwd=directory, check=False)
        if done.returncode != 0 or done.stderr.strip():
            raise BuildError(f"the coverage build failed ({' '.join(cmd)}):\n{done.stderr}")
    ran = subprocess.run([str(exe)], input=stream, capture_output=True, cwd=directory,
                         check=False)
    if ran.returncode != 0:
        raise BuildError(f"the coverage driver exited {ran.returncode}: {ran.stderr!r}")
    out = []
    for n in UNIT_SOURCES:
        gcov = subprocess.run(["gcov", "-b", "-c", "-o", str(directory), n],
                              capture_output=True, text=True, cwd=directory, check=False)
        text = gcov.stdout
        section = text[text.index(f"File '{n}'"):] if f"File '{n}'" in text else text
        out.append(_parse_gcov(n, section, directory / f"{n}.gcov"))
    return out, ran.stdout


def _percent(text: str, label: str) -> tuple[float, int]:
    for line in text.splitlines():
        if line.startswith(label):
            pct, _, count = line.split(":", 1)[1].strip().partition("% of ")
            return float(pct), int(count)
    return 0.0, 0


def _parse_gcov(name: str, text: str, annotated: Path) -> Coverage:
    lines = _percent(text, "Lines executed")
    branches = _percent(text, "Branches executed")
    taken = _percent(text, "Taken at least once")
    missed = []
    if annotated.exists():
        source_line = ""
        for row in annotated.read_text().splitlines():
            parts = row.split(":", 2)
            if len(parts) == 3 and parts[1].strip().isdigit():
                source_line = f"{name}:{parts[1].strip()}: {parts[2].strip()}"
            elif row.startswith("branch") and ("never executed" in row
                                               or row.split("taken ")[-1].split()[0] == "0"):
                if not missed or missed[-1] != source_line:
                    missed.append(source_line)
    return Coverage(name, lines[0], lines[1], branches[0], branches[1], taken[0], tuple(missed))


def stack_bound(entry: str = "trigger_step_values") -> tuple[int, list[str]]:
    """The worst-case stack of a call into the unit, bytes, from GCC's own accounting.

    The unit is compiled as released (:data:`FLAGS`, ``-O2``) with ``-fstack-usage`` and
    ``-fcallgraph-info=su``; the bound is the largest sum of static frame sizes along a
    call path from ``entry`` (no recursion, so the paths are finite). Library calls
    (memset, memcpy) count as frames of 0 bytes, and are named in the path.

    Returns
    -------
    (int, list of str)
        The bound and its deepest path (``name (bytes)``).
    """
    import re

    with tempfile.TemporaryDirectory(prefix="chute-su-") as tmp:
        work = Path(tmp)
        for n in [*UNIT_SOURCES, *HEADERS]:
            shutil.copy2(source_dir() / n, work / n)
        cmd = [compiler(), *FLAGS, "-fstack-usage", "-fcallgraph-info=su", "-c",
               *UNIT_SOURCES]
        done = subprocess.run(cmd, capture_output=True, text=True, cwd=work, check=False)
        if done.returncode != 0:
            raise BuildError(f"the stack-usage build failed: {done.stderr}")
        text = "".join((work / f"{Path(n).stem}.ci").read_text() for n in UNIT_SOURCES)
    sizes: dict[str, int] = {}
    for title, label in re.findall(r'node: \{ title: "([^"]+)" label: "([^"]*)"', text):
        m = re.search(r"(\d+) bytes \((static|dynamic[^)]*)\)", label)
        if m and m.group(2) != "static":
            raise BuildError(f"{title} has a {m.group(2)} stack frame: no bound")
        sizes[title] = int(m.group(1)) if m else 0
    calls: dict[str, list[str]] = {}
    for src, dst in re.findall(r'edge: \{ sourcename: "([^"]+)" targetname: "([^"]+)"', text):
        calls.setdefault(src, []).append(dst)

    def deepest(fn: str, seen: tuple[str, ...]) -> tuple[int, list[str]]:
        if fn in seen:
            raise BuildError(f"recursion through {fn}: no stack bound")
        best: tuple[int, list[str]] = (0, [])
        for callee in calls.get(fn, []):
            got = deepest(callee, (*seen, fn))
            if got[0] > best[0] or not best[1]:
                best = got
        own = sizes.get(fn, 0)
        return own + best[0], [f"{fn} ({own})", *best[1]]

    return deepest(entry, ())


def main(argv: Sequence[str] | None = None) -> int:
    """``python -m sim.ccore build [variant ...]``: compile and print each path;
    ``python -m sim.ccore table``: write ``flightsw/c/trigger_table.h``."""
    args = list(sys.argv[1:] if argv is None else argv)
    if args == ["table"]:
        path = source_dir() / "trigger_table.h"
        path.write_text(table_header())
        print(f"wrote {path}")
        return 0
    if not args or args[0] != "build":
        print("usage: python -m sim.ccore build [release|driver|sanitize ...]\n"
              "       python -m sim.ccore table", file=sys.stderr)
        return 2
    unknown = [v for v in args[1:] if v not in VARIANT_FLAGS]
    if unknown:
        print(f"chute: no C build variant {', '.join(map(repr, unknown))}: each is one of "
              f"{', '.join(sorted(VARIANT_FLAGS))}", file=sys.stderr)
        return 2
    try:
        for variant in args[1:] or ["release"]:
            path = build(variant)
            print(f"{variant}: {path}")
        lib = library()
        print(f"state {lib.trigger_sizeof(0)} bytes, parameters {lib.trigger_sizeof(1)} bytes")
    except BuildError as exc:
        print(f"chute: {exc}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
