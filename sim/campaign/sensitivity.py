"""Which dispersed inputs drive the deploy conditions: variance shares with bootstrap CIs.

Estimator: the semi-partial R^2 of a linear regression (ordinary least
squares on standardised inputs, categorical inputs as one-hot groups)::

    share_j = R^2(all inputs) - R^2(all inputs but j)

the fraction of the output's variance that input j explains beyond the
others. For independent inputs (a campaign's dispersions are drawn
independently) and a linear response it equals the squared standardised
regression coefficient SRC_j^2 = (b_j sigma_j / sigma_y)^2 (Saltelli et al.,
*Global Sensitivity Analysis: The Primer*, 2008, section 1.2.5), and the shares
sum to R^2; R^2 well below 1 says the response is non-linear or interacting
and the shares rank only its linear part. The 95% intervals are percentile
bootstrap intervals over runs (Efron and Tibshirani, 1993, chapter 13; 200
resamples, seeded, so a summary is reproducible).
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np


class SensitivityError(ValueError):
    """A results table the ranking cannot be computed from (the message says why)."""


#: The deploy quantities ranked.
OUTPUTS = ("deploy_velocity_mps", "deploy_altitude_m", "deploy_mach",
           "deploy_dynamic_pressure_pa")
BOOTSTRAP_RESAMPLES = 200
BOOTSTRAP_SEED = 20261217


def _design_matrix(inputs: dict[str, np.ndarray]) -> tuple[np.ndarray, list[tuple[str, slice]]]:
    """Standardised columns (one-hot for text), and each input's column span."""
    blocks: list[np.ndarray] = []
    spans: list[tuple[str, slice]] = []
    col = 0
    for name, x in inputs.items():
        if x.dtype.kind in "OUS":
            levels = sorted(set(x.tolist()))
            if len(levels) < 2:  # one level in this (re)sample: no variance to explain
                continue
            block = np.column_stack([(x == v).astype(float) for v in levels[1:]])
        else:
            block = x.astype(float)[:, None]
        block = block - block.mean(axis=0)
        sd = block.std(axis=0)
        block = block[:, sd > 0] / sd[sd > 0]
        if block.shape[1] == 0:
            continue
        blocks.append(block)
        spans.append((name, slice(col, col + block.shape[1])))
        col += block.shape[1]
    return (np.column_stack(blocks) if blocks else np.zeros((len(next(iter(inputs.values()),
                                                                       [])), 0))), spans


def _r2(x: np.ndarray, y: np.ndarray) -> float:
    if x.shape[1] == 0:
        return 0.0
    a = np.column_stack([np.ones(len(y)), x])
    coef, *_ = np.linalg.lstsq(a, y, rcond=None)
    resid = y - a @ coef
    total = float(np.sum((y - y.mean()) ** 2))
    return 1.0 - float(np.sum(resid ** 2)) / total if total > 0 else 0.0


#: The smallest eigenvalue of the standardised inputs' correlation matrix, over its
#: largest, below which :func:`shares` refits each reduced model by least squares
#: instead of reading the drops from one factorisation (collinear or rank-deficient
#: inputs, as in a bootstrap resample of barely more runs than columns).
WELL_CONDITIONED = 1e-8


#: How :func:`shares` computes: ``"factored"`` (one factorisation for every input) or
#: ``"refitted"`` (a least-squares fit per reduced model: the reference, and what each
#: resample did before issue 27).
METHODS = ("factored", "refitted")


def shares(inputs: dict[str, np.ndarray], y: np.ndarray,
           method: str = "factored") -> tuple[dict[str, float], float]:
    """(share of each input, R^2 of the full regression): the estimator above.

    One factorisation serves every input: with centred y and the standardised (so
    centred) design X, the fit is b = G^-1 X'y with G = X'X, R^2 = b'X'y / S_yy, and
    dropping input j's columns J raises the residual sum of squares by
    b_J' [(G^-1)_JJ]^-1 b_J (the partitioned-inverse form of the extra sum of squares,
    Seber and Lee, *Linear Regression Analysis*, 2003, section 4.5), so
    share_j = that / S_yy. Where G is near singular each reduced model is fitted
    again by least squares (:data:`WELL_CONDITIONED`), as ``method="refitted"`` does
    for every input.
    """
    if method not in METHODS:
        raise ValueError(f"unknown method {method!r}; known: {', '.join(METHODS)}")
    x, spans = _design_matrix(inputs)
    if method == "refitted":
        return _refitted_shares(x, spans, y)
    yc = y - y.mean()
    total = float(yc @ yc)
    if x.shape[1] == 0 or not total > 0:
        return dict.fromkeys((name for name, _ in spans), 0.0), 0.0
    g = x.T @ x
    scale = np.linalg.eigvalsh(g)
    if not scale[0] > WELL_CONDITIONED * scale[-1]:
        return _refitted_shares(x, spans, y)
    chol = np.linalg.cholesky(g)
    inverse = np.linalg.inv(chol)
    g_inv = inverse.T @ inverse
    b = g_inv @ (x.T @ yc)
    full = float(b @ (x.T @ yc)) / total
    out = {}
    for name, span in spans:
        bj = b[span]
        drop = float(bj @ np.linalg.solve(g_inv[span, span], bj)) / total
        out[name] = max(0.0, drop)
    return out, full


def _refitted_shares(x: np.ndarray, spans: list[tuple[str, slice]],
                     y: np.ndarray) -> tuple[dict[str, float], float]:
    """:func:`shares` by one least-squares fit per reduced model (any rank)."""
    full = _r2(x, y)
    out = {}
    for name, span in spans:
        keep = np.ones(x.shape[1], bool)
        keep[span] = False
        out[name] = max(0.0, full - _r2(x[:, keep], y))
    return out, full


def sensitivity(inputs: dict[str, np.ndarray], outputs: dict[str, np.ndarray],
                resamples: int = BOOTSTRAP_RESAMPLES, method: str = "factored",
                ) -> dict[str, Any]:
    """Per output: inputs ranked by share with 95% bootstrap intervals, R^2 and the
    runs used (finite outputs only).

    Parameters
    ----------
    inputs : dict of arrays
        Each dispersed input, one value per run (numbers, or text for a choice).
    outputs : dict of arrays
        Each output, one value per run (NaN where the run did not deploy).
    resamples : int
        Bootstrap resamples.
    method : str
        How each (re)sample's shares are computed (:data:`METHODS`).
    """
    rng = np.random.default_rng(BOOTSTRAP_SEED)
    result: dict[str, Any] = {"estimator": "semi-partial R^2 of OLS on standardised inputs "
                              "(= SRC^2 for independent inputs), 95% percentile bootstrap",
                              "outputs": {}}
    for out_name, y_all in outputs.items():
        ok = np.isfinite(y_all)
        n = int(ok.sum())
        xin = {k: v[ok] for k, v in inputs.items()}
        need = runs_needed(xin)
        if n < need:
            # runs <= coefficients: the fit passes through every point (R^2 = 1, every
            # share 0) and ranks nothing
            result["outputs"][out_name] = {
                "runs": n, "r2": None, "ranking": [], "runs_needed": need,
                "refused": f"{n} runs with a finite {out_name} for {len(xin)} inputs "
                           f"({need - 2} regression columns, a choice counting one per level "
                           f"but its first): the fit needs at least {need} runs (the "
                           "columns, the intercept and one degree of freedom for the "
                           "residual)"}
            continue
        y = y_all[ok].astype(float)
        point, r2 = shares(xin, y, method)
        boots = {k: [] for k in point}
        for _ in range(resamples):
            idx = rng.integers(0, n, n)
            s, _ = shares({k: v[idx] for k, v in xin.items()}, y[idx], method)
            for k in boots:
                boots[k].append(s.get(k, 0.0))
        ranking = [{"input": k, "share": v,
                    "interval_95": [float(np.percentile(boots[k], 2.5)),
                                    float(np.percentile(boots[k], 97.5))]}
                   for k, v in sorted(point.items(), key=lambda kv: -kv[1])]
        result["outputs"][out_name] = {"runs": n, "r2": r2, "ranking": ranking}
    return result


def runs_needed(inputs: dict[str, np.ndarray]) -> int:
    """The fewest runs whose OLS fit over ``inputs`` has a residual: the design matrix's
    columns (a choice contributes one per level but its first), the intercept and one
    degree of freedom."""
    x, _ = _design_matrix(inputs) if inputs else (np.zeros((0, 0)), [])
    return x.shape[1] + 2


def refusals(result: dict[str, Any]) -> list[str]:
    """Why outputs of a :func:`sensitivity` result were not ranked (empty if all were)."""
    return [r["refused"] for r in result["outputs"].values() if "refused" in r]


def input_columns(table: Any) -> list[str]:
    """A results table's input columns: those between ``seed_stream_id`` and ``deployed``
    (the schema's order, :func:`sim.campaign.runner.result_columns`).

    Raises
    ------
    SensitivityError
        The table lacks either column (results of another layout).
    """
    names = list(table.column_names)
    missing = [c for c in ("seed_stream_id", "deployed") if c not in names]
    if missing:
        raise SensitivityError(f"the results have no {' or '.join(missing)} column, which "
                               "delimits their input columns in this version's schema: "
                               "written by another version; run the campaign again to rank "
                               "its inputs")
    return names[names.index("seed_stream_id") + 1:names.index("deployed")]


def sensitivity_from_table(table: Any, spec: Any = None,
                           resamples: int = BOOTSTRAP_RESAMPLES,
                           method: str = "factored") -> dict[str, Any]:
    """:func:`sensitivity` of a campaign results table over its varying inputs."""
    inputs: dict[str, np.ndarray] = {}
    for c in input_columns(table):
        raw = table.column(c).to_pylist()
        x = np.array(raw, dtype=object if isinstance(raw[0], str) else float)
        if x.dtype == object:
            if len(set(raw)) > 1:
                inputs[c] = x
        elif np.all(np.isfinite(x)) and float(np.std(x)) > 0.0:
            inputs[c] = x
    outputs = {o: np.asarray(table.column(o).to_numpy(zero_copy_only=False), float)
               for o in OUTPUTS}
    return sensitivity(inputs, outputs, resamples, method)


def sensitivity_figure(result: dict[str, Any], title: str = "") -> Any:
    """One panel per output: each input's share with its 95% interval (a Figure)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    outs = result["outputs"]
    fig, axes = plt.subplots(len(outs), 1, figsize=(8, 2.0 + 1.6 * len(outs)), squeeze=False,
                             layout="constrained")
    for ax, (name, r) in zip(axes[:, 0], outs.items(), strict=True):
        rank = r["ranking"][:8]
        labels = [e["input"] for e in rank][::-1]
        vals = np.array([e["share"] for e in rank][::-1])
        lo = np.array([e["interval_95"][0] for e in rank][::-1])
        hi = np.array([e["interval_95"][1] for e in rank][::-1])
        ax.barh(labels, vals, color="tab:blue", alpha=0.8, label="share")
        # the interval as its own segment: a bootstrap interval of a clipped, biased
        # share need not contain the point estimate, so it is not drawn as +- error
        ypos = np.arange(len(labels))
        ax.hlines(ypos, lo, hi, color="black", lw=1.2, label="95% bootstrap interval")
        ax.plot(np.concatenate([lo, hi]), np.concatenate([ypos, ypos]), "|", color="black",
                ms=8, label="its ends")
        r2 = r["r2"]
        ax.set_title(f"{name}: R^2 = {r2:.3f}" if r2 is not None and math.isfinite(r2)
                     else name, fontsize=9)
        ax.set_xlim(0.0, 1.0)
        ax.grid(True, axis="x", alpha=0.3)
        ax.tick_params(labelsize=8)
        ax.legend(fontsize=6, loc="lower right")
    axes[-1, 0].set_xlabel("share of the output's variance (dimensionless)")
    fig.suptitle(title or "Sensitivity of the deploy conditions", fontsize=10)
    return fig


def plot_sensitivity(result: dict[str, Any], path: Path, title: str = "") -> None:
    """:func:`sensitivity_figure` as a PNG, written atomically."""
    import matplotlib.pyplot as plt

    from sim.files import save_figure_atomic

    fig = sensitivity_figure(result, title)
    try:
        save_figure_atomic(fig, path)
    finally:
        plt.close(fig)
