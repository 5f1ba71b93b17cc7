"""Campaign results: rows, chunked Parquet files with checksums, manifest, summary.

Layout of an output directory::

    manifest.json                  config, its hash, root seed, code version, times, status
    chunks/chunk-<start>.parquet   rows [start, stop), written atomically
    chunks/chunk-<start>.json      its run range, row count and sha256
    results.parquet                every row in run order (written last, atomically)
    histories.parquet              per-tick histories of the first N runs (--keep-history)
    summary.json                   the summary (also printed)

A chunk counts as done only if its sidecar exists, names the campaign's config
hash and the chunk's run range, and the Parquet file's sha256 matches; anything
else is recomputed on ``--resume``. Files are written to a temporary name,
fsynced and renamed, so an interrupted write leaves no half file under a
final name.
"""

from __future__ import annotations

import hashlib
import json
import math
import re
import subprocess
from collections.abc import Iterable
from functools import partial
from pathlib import Path
from typing import Any

import numpy as np

from sim.closedloop.scenario import QUALIFICATION_TABLE
from sim.files import OutputWriteError, write_atomic, write_json_atomic

#: Percentiles of the summary (3-sigma, 1%, 5%, median and their mirrors).
PERCENTILES = (0.135, 1.0, 5.0, 50.0, 95.0, 99.0, 99.865)
#: Deploy quantities summarised and plotted.
DEPLOY_QUANTITIES = ("deploy_velocity_mps", "deploy_altitude_m", "deploy_mach",
                     "deploy_dynamic_pressure_pa", "deploy_heating_ratio")
#: 2: the ``verdict_min_dynamic_pressure`` column (a canopy's inflation floor); 3: the
#: ``m_over_a_kg_m2`` input column for a C_D(Mach) vehicle (was ``m_over_cda_kg_m2``), the
#: campaign's ``overrides`` and ``warnings`` in the manifest.
SCHEMA_VERSION = 3


class CampaignIOError(OutputWriteError):
    """An output directory problem (refused, unreadable, disk full)."""


#: :func:`sim.files.write_atomic` and :func:`sim.files.write_json_atomic` raising
#: :class:`CampaignIOError`, the campaign's error.
write_file = partial(write_atomic, error=CampaignIOError)
write_json = partial(write_json_atomic, error=CampaignIOError)


def code_version() -> str:
    """The package version and, in a git checkout, the commit (``+dirty`` if modified)."""
    from importlib.metadata import PackageNotFoundError, version

    try:
        v = version("chute")
    except PackageNotFoundError:
        v = "unknown"
    root = Path(__file__).resolve().parents[2]
    try:
        commit = subprocess.run(["git", "rev-parse", "HEAD"], cwd=root, capture_output=True,
                                text=True, timeout=10, check=True).stdout.strip()
        dirty = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"],
                               cwd=root, capture_output=True, text=True, timeout=10,
                               check=True).stdout.strip()
        return f"{v}+g{commit[:12]}" + ("-dirty" if dirty else "")
    except (OSError, subprocess.SubprocessError):
        return v


def sha256_file(path: Path) -> str:
    """Hex sha256 of a file."""
    h = hashlib.sha256()
    with path.open("rb") as fh:
        for block in iter(lambda: fh.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def _changes(old: dict[str, Any], inputs: list[dict[str, str]] | None, code: str) -> str:
    """What differs between a manifest's inputs and code and these ("" if unknown)."""
    parts = []
    if inputs is not None and isinstance(old.get("input_files"), list):
        before = {f.get("path"): f.get("sha256") for f in old["input_files"]
                  if isinstance(f, dict)}
        now = {f["path"]: f["sha256"] for f in inputs}
        edited = sorted(p for p in now if p in before and before[p] != now[p])
        added = sorted(p for p in now if p not in before)
        gone = sorted(p for p in before if p not in now)
        parts += [f"{p} (edited since the results were started)" for p in edited]
        parts += [f"{p} (a new input)" for p in added]
        parts += [f"{p} (no longer an input)" for p in gone]
    if code and old.get("code_sha256") and old["code_sha256"] != code:
        parts.append("the code (sim/, flightsw/) changed since the results were started")
    return "; ".join(parts)


class ResultStore:
    """The output directory of one campaign."""

    def __init__(self, root: Path) -> None:
        self.root = root
        self.chunks = root / "chunks"
        self.manifest_path = root / "manifest.json"
        self.results_path = root / "results.parquet"
        self.histories_path = root / "histories.parquet"
        self.summary_path = root / "summary.json"

    # ------------------------------------------------------------ manifest
    def read_manifest(self) -> dict[str, Any] | None:
        """The manifest, or None if the directory holds none."""
        if not self.manifest_path.exists():
            return None
        try:
            manifest = json.loads(self.manifest_path.read_text())
        except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
            raise CampaignIOError(f"{self.manifest_path}: unreadable manifest ({exc}); "
                                  "move the directory aside") from None
        if not isinstance(manifest, dict):
            raise CampaignIOError(f"{self.manifest_path}: malformed manifest (a JSON "
                                  f"{type(manifest).__name__}, not an object); move the "
                                  "directory aside")
        return manifest

    def open(self, config_hash: str, resume: bool,
             inputs: list[dict[str, str]] | None = None, code: str = ""
             ) -> dict[str, Any] | None:
        """Check the directory may take this campaign; returns the old manifest if resuming.

        ``inputs`` (``{"path", "sha256"}`` of each input file) and ``code`` (the code's
        sha256) only name, when the hashes differ, what changed since the directory's
        manifest was written.

        Raises
        ------
        CampaignIOError
            The directory holds another campaign's results, or results without
            ``--resume``, or is not a directory.
        """
        if self.root.exists() and not self.root.is_dir():
            raise CampaignIOError(f"--out {self.root}: exists and is not a directory")
        old = self.read_manifest()
        if old is None:
            if self.root.exists() and any(self.root.iterdir()) and not resume:
                raise CampaignIOError(f"--out {self.root}: directory is not empty and holds no "
                                      "campaign manifest; choose an empty or new directory")
            return None
        if old.get("config_hash") != config_hash:
            changed = _changes(old, inputs, code)
            raise CampaignIOError(
                f"--out {self.root}: holds results of another campaign (config hash "
                f"{str(old.get('config_hash'))[:12]}..., this one {config_hash[:12]}...)"
                + (f": {changed}" if changed else "") + "; choose another directory, or "
                "restore what changed to complete these results")
        if old.get("schema_version") != SCHEMA_VERSION:
            raise CampaignIOError(
                f"--out {self.root}: holds results of schema {old.get('schema_version')!r}; "
                f"this version writes schema {SCHEMA_VERSION} (other columns), so they cannot "
                "be resumed; choose another directory")
        if not resume:
            raise CampaignIOError(f"--out {self.root}: already holds this campaign's results "
                                  f"(status {old.get('status')}); pass --resume to complete "
                                  "them or choose another directory")
        return old

    def write_manifest(self, manifest: dict[str, Any]) -> None:
        """Write the manifest atomically (the directory is created first)."""
        try:
            self.root.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise CampaignIOError(f"--out {self.root}: cannot create the directory: "
                                  f"{exc.strerror or exc}") from None
        write_json(self.manifest_path, manifest)

    def verified_results(self) -> dict[str, Any]:
        """The manifest of a complete campaign whose ``results.parquet`` matches its sha256.

        Raises
        ------
        CampaignIOError
            No manifest, a manifest that is not a complete campaign's, a missing
            results file, or one whose bytes differ from the recorded digest
            (the message names the file).
        """
        manifest = self.read_manifest()
        if manifest is None:
            raise CampaignIOError(f"{self.root}: no campaign manifest (manifest.json); run "
                                  "the campaign first")
        problems = []
        if manifest.get("status") != "complete":
            problems.append(f"status is {manifest.get('status')!r}, not 'complete' (finish it "
                            "with --resume)")
        digest = manifest.get("results_sha256")
        if not (isinstance(digest, str) and len(digest) == 64):
            problems.append("results_sha256 is missing or not a sha256 digest")
        for key in ("campaign", "campaign_path", "root_seed", "config_hash"):
            if key not in manifest:
                problems.append(f"{key} is missing")
        if problems:
            raise CampaignIOError(f"{self.manifest_path}: not a complete campaign's manifest: "
                                  + "; ".join(problems))
        if not self.results_path.is_file():
            raise CampaignIOError(f"{self.results_path}: missing; the manifest records a "
                                  "complete campaign")
        try:
            got = sha256_file(self.results_path)
        except OSError as exc:
            raise CampaignIOError(f"{self.results_path}: unreadable ({exc.strerror or exc})"
                                  ) from None
        if got != digest:
            raise CampaignIOError(
                f"{self.results_path}: corrupt: its sha256 {got[:16]}... differs from the "
                f"manifest's {str(digest)[:16]}...; the same campaign command with --resume "
                "rebuilds it from its checksummed chunks")
        return manifest

    # -------------------------------------------------------------- chunks
    def chunk_paths(self, start: int) -> tuple[Path, Path]:
        """Parquet file and sidecar of the chunk starting at run ``start``."""
        return (self.chunks / f"chunk-{start:09d}.parquet",
                self.chunks / f"chunk-{start:09d}.json")

    def chunk_done(self, start: int, stop: int, config_hash: str) -> bool:
        """True if the chunk is complete and its checksum matches."""
        data, side = self.chunk_paths(start)
        if not (data.exists() and side.exists()):
            return False
        try:
            meta = json.loads(side.read_text())
            return (meta.get("config_hash") == config_hash and meta.get("start") == start
                    and meta.get("stop") == stop and meta.get("rows") == stop - start
                    and meta.get("sha256") == sha256_file(data))
        except (OSError, json.JSONDecodeError):
            return False

    def write_chunk(self, start: int, stop: int, table: Any, config_hash: str) -> None:
        """Write a chunk's Parquet file, then its sidecar (both atomically)."""
        import pyarrow.parquet as pq

        run_index = table.column("run_index").to_pylist()
        if run_index != list(range(start, stop)):
            raise RuntimeError(f"chunk {start}: rows are not runs {start}..{stop - 1}")
        self.chunks.mkdir(parents=True, exist_ok=True)
        data, side = self.chunk_paths(start)
        side.unlink(missing_ok=True)  # a stale sidecar must never vouch for a new file
        write_file(data, lambda p: pq.write_table(table, p))
        write_json(side, {"start": start, "stop": stop, "rows": stop - start,
                                 "sha256": sha256_file(data), "config_hash": config_hash})

    def write_histories(self, start: int, table: Any) -> None:
        """Histories of a chunk's kept runs (merged into histories.parquet at the end)."""
        import pyarrow.parquet as pq

        self.chunks.mkdir(parents=True, exist_ok=True)
        write_file(self.chunks / f"history-{start:09d}.parquet",
                     lambda p: pq.write_table(table, p))

    def combine(self, starts: Iterable[int]) -> str:
        """Stream the chunks into results.parquet in run order; returns its sha256."""
        starts = list(starts)

        write_file(self.results_path,
                     lambda p: _concatenate([self.chunk_paths(s)[0] for s in starts], p))
        hist = sorted(self.chunks.glob("history-*.parquet"))
        if hist:
            write_file(self.histories_path, lambda p: _concatenate(hist, p))
        return sha256_file(self.results_path)


def _concatenate(files: list[Path], path: Path) -> None:
    """Stream Parquet files into one, a file at a time (memory: one chunk)."""
    import pyarrow.parquet as pq

    writer = None
    try:
        for f in files:
            t = pq.read_table(f)
            if writer is None:
                writer = pq.ParquetWriter(path, t.schema)
            writer.write_table(t)
    finally:
        if writer is not None:
            writer.close()


# ------------------------------------------------------------------ summary


def wilson_interval(successes: int, n: int, z: float = 1.959963984540054
                    ) -> tuple[float, float]:
    """Wilson score interval of a binomial proportion (95% by default).

    Wilson, E. B. (1927), J. Am. Stat. Assoc. 22, 209:
    (p + z^2/2n -+ z sqrt(p(1-p)/n + z^2/4n^2)) / (1 + z^2/n).
    """
    if n <= 0:
        return (0.0, 1.0)
    p = successes / n
    z2 = z * z
    centre = p + z2 / (2 * n)
    half = z * math.sqrt(p * (1 - p) / n + z2 / (4 * n * n))
    den = 1 + z2 / n
    return (max(0.0, (centre - half) / den), min(1.0, (centre + half) / den))


def _percentiles(x: np.ndarray) -> dict[str, float | None]:
    x = x[np.isfinite(x)]
    if x.size == 0:
        return {f"p{p:g}": None for p in PERCENTILES}
    vals = np.percentile(x, PERCENTILES)
    return {f"p{p:g}": float(v) for p, v in zip(PERCENTILES, vals, strict=True)}


#: The failure reason of a run whose drawn inputs a model refused (an unphysical draw: a
#: negative speed, an atmosphere that cannot be read): not a trial of the trigger.
INVALID_DRAW = "invalid_input"
#: Invalid draws named in a summary, each with its run and reason (the count is whole).
INVALID_DRAWS_LISTED = 20


#: A drawn value in a model's refusal ("speed = -5.0 m/s must be > 0"), not a comparison.
_DRAWN_VALUE = re.compile(r"(?<![<>!=])= [^\s,;)]+")


def refusal_kind(message: str) -> str:
    """A refusal with its drawn values taken out, so that runs refused for one reason
    count as one: ``"x = -5.0 m/s must be > 0"`` -> ``"x = <drawn> m/s must be > 0"``."""
    return _DRAWN_VALUE.sub("= <drawn>", message)


def invalid_draws(runs: np.ndarray, errors: np.ndarray, mask: np.ndarray) -> dict[str, Any]:
    """The invalid draws among ``mask``: ``count``, ``reasons`` (each kind of refusal,
    :func:`refusal_kind`, and how often) and ``first`` (up to
    :data:`INVALID_DRAWS_LISTED` ``{"run", "reason"}``, the reason whole)."""
    idx = np.flatnonzero(mask)
    reasons = _counts(np.array([refusal_kind(str(e)) for e in errors[idx]], dtype=object))
    return {"count": int(idx.size),
            "reasons": dict(sorted(reasons.items(), key=lambda kv: (-kv[1], kv[0]))),
            "first": [{"run": int(runs[i]), "reason": str(errors[i])}
                      for i in idx[:INVALID_DRAWS_LISTED]]}


def _group_summary(cols: dict[str, np.ndarray], mask: np.ndarray) -> dict[str, Any]:
    """One group's summary. Invalid draws are counted apart and excluded from P(success):
    ``runs`` counts every run of the group, ``runs_counted`` the trials of the trigger."""
    invalid = mask & (cols["failure_reason"] == INVALID_DRAW)
    counted = mask & ~invalid
    n = int(counted.sum())
    ok = int((cols["success"] & counted).sum())
    lo, hi = wilson_interval(ok, n)
    reasons: dict[str, int] = {}
    for r in cols["failure_reason"][counted & ~cols["success"]]:
        reasons[str(r)] = reasons.get(str(r), 0) + 1
    deployed = counted & cols["deployed"]
    return {
        "runs": int(mask.sum()), "runs_counted": n, "successes": ok,
        "success_probability": ok / n if n else None,
        "success_interval_95": [lo, hi],
        "invalid_draws": invalid_draws(cols["run_index"], cols["error"], invalid),
        "deployed": int(deployed.sum()),
        "failures": dict(sorted(reasons.items(), key=lambda kv: (-kv[1], kv[0]))),
        "violations": {limit: int((deployed & ~cols[c]).sum())
                       for c, limit in VERDICT_COLUMNS if c in cols},
        "deploy_reasons": _counts(cols["deploy_reason"][counted]),
        "percentiles": {q: _percentiles(cols[q][deployed]) for q in DEPLOY_QUANTITIES},
    }


def _counts(values: np.ndarray) -> dict[str, int]:
    out: dict[str, int] = {}
    for v in values:
        out[str(v)] = out.get(str(v), 0) + 1
    return dict(sorted(out.items()))


def qualification_gate(summary: dict[str, Any], require_success: float) -> dict[str, Any]:
    """Judge a campaign's summary against its gate: the 95% Wilson lower bound of
    P(success) must be at least ``require_success``.

    Returns
    -------
    dict
        ``require_success``, ``wilson_low`` (the bound), ``passed``, and what failed:
        ``failures`` (each failed run by its first failing check),
        ``violated_limits`` (every box limit deployed runs violated, with how often) and
        ``runs_needed_without_failure`` (:func:`runs_needed`), and ``invalid_draws``
        (how many runs the bound leaves out, :func:`summarise`).
    """
    low = float(summary["success_interval_95"][0])
    return {"require_success": float(require_success), "wilson_low": low,
            "invalid_draws": int(summary.get("invalid_draws", {}).get("count", 0)),
            "passed": low >= require_success, "failures": dict(summary["failures"]),
            "violated_limits": {k: v for k, v in summary.get("violations", {}).items() if v},
            "runs_needed_without_failure": runs_needed(require_success)}


def runs_needed(require_success: float, most: int = 10**9) -> int | None:
    """The fewest runs, all successful, whose 95% Wilson lower bound reaches
    ``require_success`` (None if none up to ``most`` does: a bound of 1 is never
    reached): 381 for 0.99, 1,419 for 0.9973 (both 3-sigma tails)."""
    if wilson_interval(most, most)[0] < require_success:
        return None
    lo, hi = 1, most  # the bound grows with n: the first n that reaches it
    while lo < hi:
        mid = (lo + hi) // 2
        if wilson_interval(mid, mid)[0] >= require_success:
            hi = mid
        else:
            lo = mid + 1
    return lo


#: The verdict columns of the results and the limit each tests (a run may fail several):
#: the qualification table's (:data:`sim.closedloop.scenario.QUALIFICATION_TABLE`).
VERDICT_COLUMNS = tuple((lim.verdict_column, lim.field) for lim in QUALIFICATION_TABLE)


def summarise(table: Any, sweep_columns: tuple[str, ...] | list[str] = ()) -> dict[str, Any]:
    """Success probability (Wilson 95%), failure breakdown, every violated limit and
    deploy percentiles: overall, per atmosphere and (with a sweep) per sweep point.

    Parameters
    ----------
    table : pyarrow.Table
        The results.
    sweep_columns : sequence of str
        The sweep's input columns; each distinct combination is a group of
        ``per_sweep_point`` (in the order of first appearance, the grid's).

    Notes
    -----
    An invalid draw (a run whose drawn inputs a model refused, failure reason
    :data:`INVALID_DRAW`) is no trial of the trigger: it is counted in ``invalid_draws``
    with its reason and left out of ``runs_counted``, P(success) and its interval.
    ``failures`` counts each failed run once, by its first failing check;
    ``violations`` counts every limit a deployed run violates, so a run over both the
    Mach and the q limit is counted under both.
    """
    cols = {
        "success": np.asarray(table.column("success").to_numpy(zero_copy_only=False), bool),
        "deployed": np.asarray(table.column("deployed").to_numpy(zero_copy_only=False), bool),
        "failure_reason": np.asarray(table.column("failure_reason").to_pylist(), object),
        "deploy_reason": np.asarray(table.column("deploy_reason").to_pylist(), object),
        "atmosphere": np.asarray(table.column("atmosphere").to_pylist(), object),
        "run_index": np.asarray(table.column("run_index").to_numpy(zero_copy_only=False)),
        "error": np.asarray(table.column("error").to_pylist(), object),
    }
    for q in DEPLOY_QUANTITIES:
        cols[q] = np.asarray(table.column(q).to_numpy(zero_copy_only=False), float)
    names = set(table.column_names)
    for c, _ in VERDICT_COLUMNS:
        if c in names:
            cols[c] = np.asarray(table.column(c).to_numpy(zero_copy_only=False), bool)
    everything = np.ones(len(cols["success"]), bool)
    out = _group_summary(cols, everything)
    out["per_atmosphere"] = {
        str(a): _group_summary(cols, cols["atmosphere"] == a)
        for a in sorted(set(cols["atmosphere"].tolist()))}
    if sweep_columns:
        values = [table.column(c).to_pylist() for c in sweep_columns]
        keys = list(zip(*values, strict=True))
        points = list(dict.fromkeys(keys))
        out["per_sweep_point"] = [
            {"point": dict(zip(sweep_columns, p, strict=True)),
             **_group_summary(cols, np.array([k == p for k in keys], dtype=bool))}
            for p in points]
    return out
