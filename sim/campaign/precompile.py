"""Compile ahead of time: fill the on-disk compile cache before a user's first command.

``chute compile`` (which ``make install`` runs) flies a few runs of each compiled
path a user reaches, so that numba compiles each for the types it is called with
and stores the code in the cache (``sim.jit``); the user's first ``chute campaign``
or ``chute fsw design`` then loads it in about a second instead of compiling for
minutes. Nothing here is a second copy of the code: each
stage calls the command's own function on a small input. The cache is still
checked by its call-tree stamps, so a later edit of the sources recompiles what it
touches, as before.

The stages, in order (each a :class:`Stage`):

- the campaign kernel, parallel and serial (``sim.campaign.runner.warm_up``:
  the nominal scenario's types), which also compiles
  ``sim.closedloop.flight.run(..., compiled=True)`` (the same ``fly``);
- the rotating-planet kernel, parallel (``[entry] model = "rotating"`` campaigns; its
  serial twin, for ``--only`` and Dask workers, compiles on first use);
- one run and the campaign kernel (parallel) with the trigger in C (``--fsw-core c``:
  ``sim.closedloop.flight_c``; the C library itself is built by ``make install`` before);
- for every example campaign shipped in ``configs/campaigns/``: a few runs of
  it through the kernel (its vehicle's and atmosphere's types), and its design's
  truth corridor and ratio scan (``sim.campaign.design.design`` on a few runs;
  a refusal there is expected at that size and is not an error).
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

#: Corridor runs flown per example campaign: enough for every compiled path of the
#: design (the ratio scan needs runs on both sides of each grid ratio), few enough
#: to take seconds once compiled.
RUNS_PER_MISSION = 24


@dataclass(frozen=True)
class Stage:
    """One thing to compile.

    Attributes
    ----------
    name : str
        What it compiles, as the report names it.
    run : callable
        Flies it (its result is not used).
    """

    name: str
    run: Callable[[], Any]


@dataclass(frozen=True)
class StageResult:
    """A stage's outcome.

    Attributes
    ----------
    name : str
        The stage's name.
    seconds : float
        Wall time of the stage, s.
    loaded, compiled : int
        Compiled functions (one per signature) the stage loaded from the cache, and
        compiled and stored (``sim.jit.cache_totals``).
    """

    name: str
    seconds: float
    loaded: int
    compiled: int


def _campaign_kernel(parallel: bool, model: str = "planar",
                     fsw_core: str = "python") -> Callable[[], Any]:
    def run() -> Any:
        from sim.campaign.runner import warm_up

        return warm_up(parallel=parallel, model=model, fsw_core=fsw_core)
    return run


def _c_run() -> Any:
    from sim.closedloop.flight import run
    from sim.closedloop.scenario import load_scenario

    return run(load_scenario("nominal").with_overrides(max_time_s=0.05), fsw_core="c")


def _mission_kernel(name: str) -> Callable[[], Any]:
    def run() -> Any:
        from sim.campaign.runner import compute_chunk
        from sim.campaign.spec import load_campaign

        spec = load_campaign(name, runs=RUNS_PER_MISSION)
        compute_chunk(spec, 0, 4, parallel=True)
        return compute_chunk(spec, 0, 2, parallel=False)
    return run


def _mission_design(name: str) -> Callable[[], Any]:
    def run() -> Any:
        from sim.campaign.design import DesignInfeasibleError, design
        from sim.campaign.spec import load_campaign

        try:
            return design(load_campaign(name, runs=RUNS_PER_MISSION))
        except DesignInfeasibleError:  # a corridor this small may refuse; compiled all the same
            return None
    return run


def example_campaigns() -> list[str]:
    """The campaign names shipped in ``configs/campaigns/``, sorted."""
    from sim.config import configs_dir

    return sorted(p.stem for p in configs_dir("campaigns").glob("*.toml"))


def stages() -> list[Stage]:
    """Every stage :func:`precompile` runs, in order (module docstring)."""
    out = [Stage(name="campaign kernel (parallel)",
                 run=_campaign_kernel(True)),
           Stage(name="campaign kernel (serial: --only, Dask workers)",
                 run=_campaign_kernel(False)),
           Stage(name="campaign kernel over the rotating planet ([entry] model = rotating)",
                 run=_campaign_kernel(True, "rotating")),
           Stage(name="one run with the trigger in C (chute run --fsw-core c)", run=_c_run),
           Stage(name="campaign kernel with the trigger in C (chute campaign --fsw-core c)",
                 run=_campaign_kernel(True, "planar", "c"))]
    for name in example_campaigns():
        out.append(Stage(name=f"{name}: its runs through the kernel", run=_mission_kernel(name)))
        out.append(Stage(name=f"{name}: its design's corridor and ratio scan",
                         run=_mission_design(name)))
    return out


def precompile(on_stage: Callable[[StageResult], None] | None = None) -> list[StageResult]:
    """Run every :func:`stages` stage; returns each one's :class:`StageResult`.

    Parameters
    ----------
    on_stage : callable, optional
        Called with each result as it finishes (the CLI prints it).
    """
    from sim.jit import cache_totals

    results = []
    for stage in stages():
        loaded, compiled = cache_totals()
        t = time.perf_counter()
        stage.run()
        seconds = time.perf_counter() - t
        now_loaded, now_compiled = cache_totals()
        result = StageResult(name=stage.name, seconds=seconds, loaded=now_loaded - loaded,
                             compiled=now_compiled - compiled)
        results.append(result)
        if on_stage is not None:
            on_stage(result)
    return results
