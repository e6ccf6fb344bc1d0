"""The paper's claims over several seeds: one protocol, several realizations.

One run of a preset is one realization of a chaotic preparation: its confidence
intervals are conditional on that packing, and another seed gives another packing
whose interval need not overlap. A claim about the *protocol* pools seeds.
:func:`reproduce_seeds` runs :func:`~forcenet.workflows.reproduce.reproduce` once per
seed (each in ``DIR/seed-K``, each resumable) and :func:`pool_claims` puts every claim
of :data:`~forcenet.workflows.reproduce.CLAIMS` over the seeds:

- a claim with a per-seed interval (a slope, an exponent) is pooled by random effects
  (:func:`forcenet.pooling.pool`: Paule-Mandel tau^2, modified HKSJ interval with
  k - 1 degrees of freedom, never narrower than the normal random-effects one, since
  few seeds whose estimates happen to agree would otherwise give a too-narrow HKSJ
  interval);
- a claim without one (a persisting fraction, a share, a porosity, a Vuong z) gets the
  mean over seeds with its t interval (k - 1 degrees of freedom), formed on the logit
  scale for a fraction so that it stays inside (0, 1);
- both report the between-seed standard deviation and range.

Output in ``DIR``: ``seed-K/`` (a full reproduction each), ``claims.json`` (per seed and
pooled, with each trajectory's :func:`~forcenet.io.trajectory_digest`) and
``claims.md``.
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from forcenet._safeio import atomic_open, make_dirs
from forcenet.errors import InputError

__all__ = ["reproduce_seeds", "pool_claims", "pooled_claims_table", "SCHEMA"]

#: Version of the ``claims.json`` layout.
SCHEMA = "forcenet.pooled-claims/1"

#: Columns of a claim: reading -> the run label of each reading.
_RUNS = {"1": ("ours", "ci"), "2": ("ours_2", "ci_2")}


def _test_numbers(report: Mapping, test: str | None, run: str) -> dict | None:
    """The unrounded estimate, CI, se and prediction of test ``test`` on ``run``."""
    if test is None:
        return None
    for t in report.get("tests", []):
        if t.get("name") == test and t.get("run") == run and t.get("status") == "ok":
            exact = t.get("exact") or {}
            return {
                "estimate": exact.get("estimate", t.get("estimate")),
                "ci": exact.get("ci", t.get("ci")),
                "se": exact.get("se"),
                "prediction": t.get("prediction"),
                "best_family": (t.get("details") or {}).get("best_family"),
            }
    return None


def _column(claim_rows: Sequence[dict], reports: Sequence[Mapping], seeds, reading: str):
    """One reading of one claim over the seeds, or None if no seed has it."""
    from forcenet.pooling import pool, se_from_ci
    from forcenet.report import round_sig

    ours_key, ci_key = _RUNS[reading]
    run = claim_rows[0]["run"] if reading == "1" else "isobaric-compressed"
    rows = []
    for seed, c, rep in zip(seeds, claim_rows, reports):
        if ours_key not in c or c.get(ours_key) is None:
            continue
        t = _test_numbers(rep, c.get("test"), run)
        est, ci, se = c[ours_key], c.get(ci_key), None
        if ci is not None and t is not None and t["ci"] is not None:
            # the claim is the test's own estimate: pool its unrounded numbers
            est, ci, se = t["estimate"], t["ci"], t["se"]
        rows.append({"seed": seed, "ours": est, "ci": ci, "se": se, "t": t})
    if not rows:
        return None
    y = np.array([float(r["ours"]) for r in rows])
    k = len(rows)
    col: dict[str, Any] = {
        "run": run,
        "k": k,
        "seeds": [
            {"seed": r["seed"], "ours": round_sig(r["ours"]), "ci": _ci(r["ci"])} for r in rows
        ],
        "mean": round_sig(float(np.mean(y))),
        "sd": round_sig(float(np.std(y, ddof=1))) if k > 1 else None,
        "min": round_sig(float(np.min(y))),
        "max": round_sig(float(np.max(y))),
        "pooled": None,
        "mean_ci": None,
        "mean_ci_method": None,
    }
    families = [r["t"]["best_family"] for r in rows if r["t"] and r["t"].get("best_family")]
    if families:  # a tail claim: which family each seed's likelihood picks
        col["best_family_counts"] = {f: families.count(f) for f in sorted(set(families))}
    with_ci = [r for r in rows if r["ci"] is not None]
    if k >= 2 and len(with_ci) == k:
        ses = [float(r["se"]) if r["se"] and r["se"] > 0 else se_from_ci(r["ci"]) for r in rows]
        pred = rows[0]["t"]["prediction"] if rows[0]["t"] else None
        p = pool(
            y,
            ses,
            names=[f"seed {r['seed']}" for r in rows],
            name=claim_rows[0].get("test") or "claim",
            prediction=pred,
            ci="modified-hksj",
        )
        col["pooled"] = {
            "estimate": round_sig(p.estimate),
            "ci": _ci(p.ci),
            "tau": round_sig(math.sqrt(p.tau2)),
            "i2": round_sig(p.i2),
            "q_pvalue": round_sig(p.q_pvalue),
            "method": p.method,
            "verdict": p.verdict,
        }
    elif k >= 2:
        col["mean_ci"], col["mean_ci_method"] = _mean_interval(y, bounded=_bounded(claim_rows[0]))
    return col


#: Claims that are fractions in [0, 1] (their interval is formed on the logit scale).
_FRACTIONS = ("persisting_fraction", "elastic_response", "elastic_response_y")


def _bounded(claim: Mapping) -> bool:
    return claim.get("test") in _FRACTIONS or claim.get("claim", "").startswith("Porosity")


def _mean_interval(y: np.ndarray, *, bounded: bool) -> tuple[list, str]:
    """95% t interval of the mean over seeds (:func:`forcenet.pooling.mean_interval`)."""
    from forcenet.pooling import mean_interval

    _, ci, how = mean_interval(y, fraction=bounded)
    return _ci(ci), how.replace("members", "seeds")


def _ci(ci):
    from forcenet.report import round_sig

    return None if ci is None else [round_sig(ci[0]), round_sig(ci[1])]


def pool_claims(reports: Mapping[int, Mapping]) -> list[dict]:
    """Every claim of the paper over the seeds of one preset.

    Parameters
    ----------
    reports : mapping of int to dict
        Seed -> the ``report.json`` of its reproduction (keys ``claims`` and ``tests``),
        all of one preset.

    Returns
    -------
    list of dict
        Per claim ``claim``, ``paper``, ``test``, ``run`` and ``readings``: reading
        ``"1"`` (and ``"2"`` for the isobaric claims) -> ``k``, ``seeds`` (per seed
        ``seed``, ``ours``, ``ci``), ``mean``, ``sd``, ``min``, ``max``, and either
        ``pooled`` (random-effects ``estimate``, ``ci``, ``tau``, ``i2``, ``q_pvalue``,
        ``method``, ``verdict``) or ``mean_ci`` (t interval of the mean over seeds).

    Raises
    ------
    InputError
        If the reports list different claims.
    """
    seeds = sorted(reports)
    if not seeds:
        raise InputError("pool_claims needs at least one seed's report")
    reps = [reports[s] for s in seeds]
    names = [tuple(c["claim"] for c in r["claims"]) for r in reps]
    if len(set(names)) != 1:
        raise InputError("the seeds' reports list different claims (another forcenet version?)")
    out = []
    for i, first in enumerate(reps[0]["claims"]):
        rows = [r["claims"][i] for r in reps]
        entry = {k: first.get(k) for k in ("claim", "paper", "test", "run")}
        entry["readings"] = {}
        for reading in _RUNS:
            col = _column(rows, reps, seeds, reading)
            if col is not None:
                entry["readings"][reading] = col
        out.append(entry)
    return out


def _cell_seed(col: dict | None, seed: int) -> str:
    from forcenet.report import fmt, fmt_ci

    if col is None:
        return "-"
    row = next((r for r in col["seeds"] if r["seed"] == seed), None)
    if row is None:
        return "-"
    return fmt(row["ours"]) + (f" {fmt_ci(row['ci'])}" if row["ci"] else "")


def _cell_pooled(col: dict | None) -> str:
    from forcenet.report import fmt, fmt_ci

    if col is None or col["k"] < 2:
        return "-"
    if col["pooled"] is not None:
        return f"{fmt(col['pooled']['estimate'])} {fmt_ci(col['pooled']['ci'])}"
    return f"{fmt(col['mean'])} {fmt_ci(col['mean_ci'])} (mean)"


def _cell_spread(col: dict | None) -> str:
    from forcenet.report import fmt

    if col is None or col["k"] < 2:
        return "-"
    return f"{fmt(col['sd'])} ({fmt(col['min'])} to {fmt(col['max'])})"


def _join(cells: dict[str, str]) -> str:
    if len(cells) == 1:
        return next(iter(cells.values()))
    return "; ".join(f"R{k} {v}" for k, v in cells.items())


def pooled_claims_table(claims: Sequence[dict], *, first_seed: int | None = None) -> str:
    """Markdown table of :func:`pool_claims`: seed ``first_seed``, pooled, spread.

    Parameters
    ----------
    claims : sequence of dict
        Of :func:`pool_claims` (or the ``claims`` of a ``claims.json``).
    first_seed : int, optional
        The seed shown in its own column (default: the smallest).

    Returns
    -------
    str
        The table; R1 / R2 are the two readings of the isobaric preparation.
    """
    k = max((c["k"] for e in claims for c in e["readings"].values()), default=0)
    if first_seed is None:
        first_seed = min(
            (r["seed"] for e in claims for c in e["readings"].values() for r in c["seeds"]),
            default=0,
        )
    lines = [
        f"| claim | paper | seed {first_seed} [95% CI] | over {k} seeds [95% CI] "
        "| between-seed SD (range) |",
        "|---|---|---|---|---|",
    ]
    for e in claims:
        cols = e["readings"]
        lines.append(
            "| "
            + " | ".join(
                [
                    e["claim"],
                    e["paper"],
                    _join({r: _cell_seed(c, first_seed) for r, c in cols.items()}),
                    _join({r: _cell_pooled(c) for r, c in cols.items()}),
                    _join({r: _cell_spread(c) for r, c in cols.items()}),
                ]
            )
            + " |"
        )
    return "\n".join(lines)


def _markdown(preset: str, seeds: Sequence[int], claims: list[dict]) -> str:
    seeds_txt = ",".join(str(s) for s in seeds)
    return "\n".join(
        [
            f"# The paper's claims over {len(seeds)} seeds ({preset} presets)",
            "",
            f"Produced by `forcenet reproduce --preset {preset} --seeds {seeds_txt}`. "
            "Each seed is one realization of the protocol (its own preparation); its "
            "interval is conditional on that packing. The pooled column is the protocol's: "
            "random effects over the seeds (Paule-Mandel tau^2, modified HKSJ 95% "
            "interval, t with k - 1 dof) for claims with a per-seed interval, else the "
            "mean over seeds with its t interval (marked 'mean'; on the logit scale for "
            "fractions: persisting contacts, elastic shares, porosity). R1 / R2: the two "
            "readings of the paper's isobaric preparation.",
            "",
            pooled_claims_table(claims, first_seed=seeds[0]),
            "",
        ]
    )


def _refuse_foreign_claims(out: Path, force: bool) -> None:
    """Refuse to replace a ``claims.json`` / ``claims.md`` this command did not write."""
    from forcenet.errors import OutputExistsError

    if force:
        return
    jpath = out / "claims.json"
    ours = False
    if jpath.exists():
        try:
            ours = json.loads(jpath.read_text()).get("schema") == SCHEMA
        except (ValueError, AttributeError, OSError):
            ours = False
    found = [n for n in ("claims.json", "claims.md") if (out / n).exists()]
    if found and not ours:
        raise OutputExistsError(
            f"{out}: holds {', '.join(found)} that forcenet reproduce --seeds did not write; "
            "use --force to replace them, or another --out"
        )


def reproduce_seeds(
    preset: str = "quick",
    out="runs/quick-seeds",
    seeds: Sequence[int] = (1, 2, 3, 4, 5, 6, 7, 8),
    *,
    html: bool = False,
    progress: bool = True,
    force: bool = False,
    threads: int | None = None,
    echo=print,
) -> dict[str, Any]:
    """Reproduce the paper once per seed and pool every claim over the seeds.

    Parameters
    ----------
    preset : {"quick", "paper"}
        Preset family (:data:`~forcenet.workflows.reproduce.PRESETS`).
    out : path
        Output directory: ``seed-K/`` per seed, ``claims.json``, ``claims.md``.
    seeds : sequence of int
        At least 2 distinct seeds >= 0.
    html, progress, force, threads, echo
        As for :func:`~forcenet.workflows.reproduce.reproduce` (each seed's stages are
        resumed or skipped as there).

    Returns
    -------
    dict
        ``claims`` (of :func:`pool_claims`), ``json`` and ``markdown`` (paths),
        ``seeds``.

    Raises
    ------
    InputError
        Fewer than 2 seeds, a repeated or negative seed, or an unknown preset.
    """
    from forcenet.io import trajectory_digest
    from forcenet.workflows.reproduce import PRESETS, reproduce

    seeds = [int(s) for s in seeds]
    if preset not in PRESETS:
        raise InputError(f"preset must be one of {', '.join(PRESETS)}, got {preset!r}")
    if len(seeds) < 2 or len(set(seeds)) != len(seeds) or min(seeds) < 0:
        raise InputError(f"seeds must be at least 2 distinct integers >= 0, got {seeds}")
    say = echo or (lambda *a, **k: None)
    out = Path(out)
    if out.exists() and not out.is_dir():
        raise InputError(f"--out {str(out)!r} exists and is not a directory")
    make_dirs(out)
    _refuse_foreign_claims(out, force)
    reports, digests = {}, {}
    for seed in seeds:
        say(f"== seed {seed} ==")
        res = reproduce(
            preset,
            out / f"seed-{seed}",
            seed=seed,
            html=html,
            progress=progress,
            force=force,
            threads=threads,
            echo=lambda *a, **k: None,
        )
        reports[seed] = json.loads((out / f"seed-{seed}" / "report.json").read_text())
        digests[seed] = {k: trajectory_digest(p) for k, p in res["trajectories"].items()}
    claims = pool_claims(reports)
    doc = {
        "schema": SCHEMA,
        "command": f"forcenet reproduce --preset {preset} --seeds "
        + ",".join(str(s) for s in seeds),
        "preset": preset,
        "seeds": seeds,
        "trajectory_digests": {str(s): d for s, d in digests.items()},
        "claims": claims,
    }
    jpath, mpath = out / "claims.json", out / "claims.md"
    text_json = json.dumps(doc, indent=1) + "\n"
    text_md = _markdown(preset, seeds, claims)
    with atomic_open(jpath) as fh:
        fh.write(text_json)
    with atomic_open(mpath) as fh:
        fh.write(text_md)
    say("")
    say(text_md)
    say(f"pooled claims: {mpath}")
    return {"claims": claims, "json": jpath, "markdown": mpath, "seeds": seeds}
