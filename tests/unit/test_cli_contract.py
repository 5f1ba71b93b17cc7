"""The CLI contract (chute.contract): strict JSON everywhere, progress through the
runner's hook, one set of exit codes, and every command group behind add_parsers."""

from __future__ import annotations

import io
import json
import math

import numpy as np
import pytest

from chute import cli, contract, gas_cli, hil_cli


def test_print_json_is_strict_json_with_nan_and_inf_as_null(capsys) -> None:
    contract.print_json({"a": math.nan, "b": [1.0, math.inf, -math.inf],
                         "c": np.float64("nan"), "d": np.array([1.5, np.nan]),
                         "e": (np.int64(3), True, None, "x")})
    text = capsys.readouterr().out
    # json.loads accepts NaN by default; a strict parser must accept it too
    assert json.loads(text, parse_constant=lambda c: pytest.fail(f"non-JSON constant {c}")) \
        == {"a": None, "b": [1.0, None, None], "c": None, "d": [1.5, None],
            "e": [3, True, None, "x"]}


def test_progress_on_a_pipe_prints_plain_lines_at_its_interval_and_at_the_end(
        monkeypatch: pytest.MonkeyPatch) -> None:
    err = io.StringIO()
    monkeypatch.setattr("sys.stderr", err)
    p = contract.Progress(interval_s=3600.0)
    p(0, 10, False)
    p(5, 10, False)  # within the interval: nothing
    p(10, 10, True)
    lines = err.getvalue().splitlines()
    assert len(lines) == 2 and lines[0].startswith("campaign: 0/10 runs")
    assert lines[1].startswith("campaign: 10/10 runs")


def test_progress_on_a_terminal_is_a_tqdm_bar(monkeypatch: pytest.MonkeyPatch) -> None:
    class Tty(io.StringIO):
        def isatty(self) -> bool:
            return True

    err = Tty()
    monkeypatch.setattr("sys.stderr", err)
    p = contract.Progress()
    p(0, 4, False)
    p(4, 4, True)
    assert p.bar is not None and p.bar.n == 4 and "4/4" in err.getvalue()


def test_every_command_group_adds_its_parsers_and_shares_the_exit_codes() -> None:
    import ast
    import inspect

    assert (contract.EXIT_OK, contract.EXIT_FAILED, contract.EXIT_USAGE) == (0, 1, 2)
    for group in (cli, gas_cli, hil_cli):
        assert callable(group.add_parsers)
        tree = ast.parse(inspect.getsource(group))
        # exit codes and JSON printing live in chute.contract alone
        own = {t.id for n in ast.walk(tree) if isinstance(n, ast.Assign)
               for t in n.targets if isinstance(t, ast.Name)}
        assert not {n for n in own if n.startswith("EXIT_")}, group.__name__
        dumps = [n for n in ast.walk(tree) if isinstance(n, ast.Attribute)
                 and n.attr == "dumps" and isinstance(n.value, ast.Name) and n.value.id == "json"]
        assert not dumps, f"{group.__name__} prints JSON itself"
    names = set(cli.build_parser()._subparsers._group_actions[0].choices)
    assert {"run", "campaign", "sil", "simulate", "replay", "cone", "mhd", "fsw"} <= names


class _InterruptedFinalizer:
    """An object whose finalizer is where SIGINT lands, as numba's LLVM objects are."""

    def __del__(self) -> None:
        import os
        import signal

        os.kill(os.getpid(), signal.SIGINT)
        # the handler runs at the next bytecode, still inside the finalizer
        for _ in range(1000):
            pass


def test_an_interrupt_a_finalizer_swallows_is_kept_and_raised_at_the_next_check(
        monkeypatch: pytest.MonkeyPatch) -> None:
    import gc
    import signal
    import sys

    # the interpreter's hook prints "Exception ignored ... Traceback"; record instead
    printed: list[type] = []
    monkeypatch.setattr(sys, "unraisablehook", lambda u: printed.append(u.exc_type))
    before_handler, before_hook = signal.getsignal(signal.SIGINT), sys.unraisablehook
    latch = contract.InterruptLatch()
    with latch.installed():
        latch.check()  # nothing yet
        obj = _InterruptedFinalizer()
        del obj
        gc.collect()
        # the interpreter went on past the finalizer's KeyboardInterrupt ...
        assert latch.requested
        with pytest.raises(KeyboardInterrupt):
            latch.check()  # ... and the commit point raises it again
    # ... without an "Exception ignored" traceback
    assert printed == []
    # and the block leaves the process as it found it
    assert signal.getsignal(signal.SIGINT) is before_handler
    assert sys.unraisablehook is before_hook
    assert not latch.requested


def test_an_unrelated_finalizer_error_still_reaches_the_previous_hook(
        monkeypatch: pytest.MonkeyPatch) -> None:
    import sys

    seen: list[type] = []
    monkeypatch.setattr(sys, "unraisablehook", lambda u: seen.append(u.exc_type))

    class Broken:
        def __del__(self) -> None:
            raise ValueError("not an interrupt")

    with contract.InterruptLatch().installed():
        obj = Broken()
        del obj
    assert seen == [ValueError]


def test_an_interrupt_outside_a_commands_handlers_exits_130_without_a_traceback(
        monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]) -> None:
    # as when SIGINT lands while a command prints its first progress line
    def interrupted(args: object) -> int:
        raise KeyboardInterrupt

    monkeypatch.setattr(cli, "_cmd_compile", interrupted)
    try:
        code = cli.main(["compile"])
    except KeyboardInterrupt:  # caught here, so a broken guard fails this test, not the run
        pytest.fail("the interrupt escaped chute.cli.main")
    assert code == contract.EXIT_INTERRUPTED == 130
    err = capsys.readouterr().err
    assert "chute: interrupted" in err and "Traceback" not in err
