"""Reproduce the paper from nothing: simulate its loading paths, report, compare.

:func:`reproduce` runs the ``{preset}-hydrostatic``, ``{preset}-isobaric`` and
``{preset}-isobaric-compressed`` presets of :mod:`sims.presets` (imported lazily:
forcenet never imports sims at import time), then builds one
:class:`~forcenet.report.Report` over the three trajectories and puts each of the
paper's claims next to our number with its 95% CI (:func:`paper_claims`). The paper's
isobaric preparation has two readings (:data:`READINGS`): jammed at the test pressure
(``isobaric``), or jammed at 0.01 kN/m as the hydrostatic test and compressed with
friction (``isobaric-compressed``); the claims on the isobaric run show both side by
side. Output in ``DIR``:

- ``{preset}-hydrostatic.gsd``, ``{preset}-isobaric.gsd``,
  ``{preset}-isobaric-compressed.gsd``: the trajectories;
- ``report.md``, ``report.json``, ``*.png`` (and ``report.html`` with ``html=True``):
  the report, with the claim-by-claim table first;
- ``reproduce.json``: the stage ledger that makes reruns resumable.

Resuming: a simulation stage is skipped when its trajectory is finished (the ledger
records its frame count after a successful run and the file still has them, valid);
an unfinished one is continued from its checkpoint (``simulate --resume``). The report
stage is skipped when ``report.json`` exists and was built from the same trajectory
files (size and modification time in the ledger) by the same analysis code (a hash of
forcenet's sources).
"""

from __future__ import annotations

import json
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from forcenet._safeio import StagedDir, atomic_open, make_dirs
from forcenet.errors import FileFormatError, InputError

__all__ = ["PRESETS", "KINDS", "READINGS", "CLAIMS", "paper_claims", "reproduce", "claims_table"]

#: Preset families: ``{family}-hydrostatic``, ``{family}-isobaric`` and
#: ``{family}-isobaric-compressed`` in sims.presets.
PRESETS = ("quick", "paper")
#: The runs of a reproduction, each the preset ``{family}-{kind}``.
KINDS = ("hydrostatic", "isobaric", "isobaric-compressed")

#: The paper's claims: (claim, the paper's number, test name, run label, kind).
CLAIMS: tuple[tuple[str, str, str, str], ...] = (
    (
        "Eq. 4 slope, hydrostatic increment at p = 0.2 -> 0.21 kN/m (Fig. 2)",
        "1 (binned means near the 1-to-1 line, slight deviation)",
        "hydrostatic_growth",
        "hydrostatic",
    ),
    (
        "Eq. 5 collapse f/f0 = p/p0 from p0 = 0.2 kN/m (Fig. 3), force-weighted slope",
        "1 (collapse onto the 1-to-1 line)",
        "hydrostatic_collapse",
        "hydrostatic",
    ),
    (
        "Persisting contacts over the hydrostatic path from p0 = 0.2 kN/m (Fig. 3)",
        "~0.92",
        "persisting_fraction",
        "hydrostatic",
    ),
    (
        "Growth kernel exponent a in df = c f^a (Eq. 1; not in the paper)",
        "1 (implied by Eq. 1)",
        "growth_kernel",
        "hydrostatic",
    ),
    (
        "Eq. 6 slope along x, isobaric increment at q/p = 0.1 (Fig. 4 top)",
        "1.0 +/- 0.066",
        "deviatoric_growth_x",
        "isobaric",
    ),
    (
        "Eq. 6 slope along y, isobaric increment at q/p = 0.1 (Fig. 4 bottom)",
        "1.0 +/- 0.028",
        "deviatoric_growth_y",
        "isobaric",
    ),
    (
        "Strong-force tail (f > <f>; Discussion): stretched-exponential shape beta "
        "(1 = exponential, 2 = Gaussian)",
        "exponential decay (beta = 1)",
        "force_tail_shape",
        "isobaric",
    ),
    (
        "Share of the Fig. 2 scatter (df about f dp/p) that is linear elastic response",
        "not measured (read as deviation from trivial proportional growth)",
        "elastic_response",
        "hydrostatic",
    ),
    (
        "Share of the Fig. 4 scatter (x and y) that is linear elastic response",
        "not measured",
        "elastic_response_y",
        "isobaric",
    ),
)

_POROSITY = (
    ("hydrostatic", "0.167 (loose, p = 0.01 kN/m)"),
    ("isobaric", "0.151 (dense, p = 1 kN/m)"),
)


#: The two readings of the paper's isobaric preparation ("prepared in a relatively dense
#: state ... under an initial confining pressure of 1 kN/m. Other simulation parameters are
#: kept the same as the hydrostatic test", which starts at 0.01 kN/m).
READINGS = {
    "1": "jammed at the test pressure 1 kN/m (frictionless jam), run `isobaric` "
    "({preset}-isobaric)",
    "2": "jammed at 0.01 kN/m as in the hydrostatic test (frictionless jam), then compressed "
    "with friction mu to 1 kN/m through the written stage `compress` (0.2, 0.21, 1 kN/m), "
    "run `isobaric-compressed` ({preset}-isobaric-compressed)",
}


def _one_claim(report, claim: str, paper: str, test: str, run: str) -> dict:
    """One claim of :data:`CLAIMS` evaluated on run ``run`` of ``report``."""
    base = {"claim": claim, "paper": paper, "test": test, "run": run}
    try:
        t = report.test(test, run)
    except KeyError:
        return {**base, "ours": None, "ci": None, "verdict": f"not computed (no run {run!r})"}
    ci = None if t.ci is None else [t.ci[0], t.ci[1]]
    ours = t.estimate
    verdict = t.verdict if t.status == "ok" else f"{t.status}: {t.reason}"
    if test.startswith("elastic_response") and t.status == "ok":
        # the claim is the share, not the slope of df_sim on df_pred
        ours, ci = t.details.get("elastic_share"), None
        if test == "elastic_response_y":
            try:
                tx = report.test("elastic_response_x", run)
                if tx.status == "ok":
                    verdict = (
                        f"x: {100 * tx.details['elastic_share']:.1f}%, y: "
                        f"{100 * ours:.1f}% elastic; " + verdict
                    )
            except KeyError:
                pass
    if test.startswith("deviatoric_growth") and t.status == "ok":
        hw = t.details.get("halfwidth")
        if hw is not None:
            verdict = f"ours {t.estimate:.4g} +/- {hw:.2g}; " + verdict
    if test == "hydrostatic_collapse" and t.status == "ok":
        med = t.details.get("last_ratio_median")
        if med is not None:
            verdict += f"; median (f/f0)/(p/p0) at the last state {med:.4g}"
        pooled = t.details.get("pooled_slope")
        if pooled is not None:
            pci = t.details.get("pooled_slope_ci")
            verdict += f"; pooled slope of f/f0 - 1 on p/p0 - 1 {pooled:.4g}" + (
                f" [{pci[0]:.4g}, {pci[1]:.4g}]" if pci else ""
            )
    if test == "hydrostatic_growth" and t.status == "ok":
        r2 = t.details.get("r2")
        if r2 is not None:
            verdict += f"; R^2 = {r2:.3g}"
    return {**base, "ours": ours, "ci": ci, "verdict": verdict}


def _porosity_claim(runs: dict, run: str, paper: str) -> dict:
    r = runs.get(run)
    if r is None:
        return {
            "claim": f"Porosity of the {run} sample",
            "paper": paper,
            "ours": None,
            "ci": None,
            "test": None,
            "run": run,
            "verdict": f"not computed (no run {run!r})",
        }
    por = r["porosity"]
    target = por.get("target")
    note = por.get("note") or ""
    verdict = (
        f"target {target}, reached {por['reached']}"
        if target is not None
        else f"reached {por['reached']} (no target recorded)"
    )
    if note and note not in verdict:
        verdict += f"; {note}"
    return {
        "claim": f"Porosity of the {run} sample, first state",
        "paper": paper,
        "ours": por["reached"],
        "ci": None,
        "test": None,
        "run": run,
        "verdict": verdict,
    }


def paper_claims(report, *, preset: str = "quick") -> list[dict]:
    """Each claim of the paper next to our number, from a reproduction report.

    Parameters
    ----------
    report : forcenet.report.Report
        With runs labelled ``hydrostatic`` and ``isobaric`` and, for the second reading
        of the isobaric preparation, ``isobaric-compressed``.
    preset : str
        Preset family, named in the readings' descriptions.

    Returns
    -------
    list of dict
        ``claim``, ``paper``, ``ours``, ``ci``, ``test``, ``run``, ``verdict``; a claim on
        the isobaric run also has ``ours_2``, ``ci_2``, ``verdict_2`` from the run
        ``isobaric-compressed`` when the report has it, and ``reading_1``/``reading_2``
        (:data:`READINGS`) saying which preparation each column is.
    """
    runs = {r.label: r.to_dict() for r in report.runs}
    second = "isobaric-compressed" in runs
    readings = {f"reading_{k}": v.format(preset=preset) for k, v in READINGS.items()}

    def with_second_reading(first: dict, make) -> dict:
        if first["run"] == "isobaric" and second:
            c2 = make("isobaric-compressed")
            first.update(ours_2=c2["ours"], ci_2=c2["ci"], verdict_2=c2["verdict"], **readings)
        return first

    out = [
        with_second_reading(
            _one_claim(report, claim, paper, test, run),
            lambda r2, a=(claim, paper, test): _one_claim(report, *a, r2),
        )
        for claim, paper, test, run in CLAIMS
    ]
    out += [
        with_second_reading(
            _porosity_claim(runs, run, paper), lambda r2, pp=paper: _porosity_claim(runs, r2, pp)
        )
        for run, paper in _POROSITY
    ]
    return out


def claims_table(claims: Sequence[dict]) -> str:
    """Plain-text table of :func:`paper_claims` for the terminal.

    Parameters
    ----------
    claims : sequence of dict
        Of :func:`paper_claims` (or the ``claims`` of a ``report.json``).

    Returns
    -------
    str
        The table, one claim per line.
    """
    from forcenet.report import fmt, fmt_ci

    two = any("ours_2" in c for c in claims)
    rows = [("claim", "paper", "ours", "95% CI")]
    if two:
        rows = [("claim", "paper", "reading 1", "95% CI", "reading 2", "95% CI")]
    for c in claims:
        r = (c["claim"], c["paper"], fmt(c["ours"]), fmt_ci(c["ci"]))
        if two:
            r += (fmt(c["ours_2"]), fmt_ci(c["ci_2"])) if "ours_2" in c else ("-", "-")
        rows.append(r)
    w = [min(max(len(r[k]) for r in rows), 72) for k in range(len(rows[0]))]
    lines = []
    for k, r in enumerate(rows):
        lines.append("  ".join(str(x)[: w[i]].ljust(w[i]) for i, x in enumerate(r)))
        if k == 0:
            lines.append("  ".join("-" * x for x in w))
    first = next((c for c in claims if "reading_1" in c), None)
    if first is not None:
        lines += ["", f"reading 1: {first['reading_1']}", f"reading 2: {first['reading_2']}"]
    for c in claims:
        lines.append("")
        lines.append(f"* {c['claim']}: {c['verdict']}")
        if c.get("verdict_2"):
            lines.append(f"  reading 2: {c['verdict_2']}")
    return "\n".join(lines)


# ---------------------------------------------------------------------------------------
# stages
# ---------------------------------------------------------------------------------------
def _ledger_path(out: Path) -> Path:
    return out / "reproduce.json"


def _load_ledger(out: Path) -> dict:
    p = _ledger_path(out)
    if not p.exists():
        return {}
    try:
        d = json.loads(p.read_text())
        return d if isinstance(d, dict) else {}
    except ValueError:
        return {}  # a damaged ledger only means: redo the stages


def _save_ledger(out: Path, ledger: dict) -> None:
    # a fresh temporary file, renamed onto the ledger: never written through a link
    # planted at a fixed temporary name
    with atomic_open(_ledger_path(out)) as fh:
        fh.write(json.dumps(ledger, indent=2) + "\n")


def _file_id(path: Path) -> list[int]:
    st = path.stat()
    return [int(st.st_size), int(st.st_mtime_ns)]


def _analysis_fingerprint() -> str:
    """Hash of forcenet's version and sources (every subpackage): a changed analysis
    redoes the report."""
    import hashlib

    import forcenet

    root = Path(forcenet.__file__).parent
    h = hashlib.sha256(forcenet.__version__.encode())
    for f in sorted(root.rglob("*.py")):
        h.update(str(f.relative_to(root)).encode())
        h.update(f.read_bytes())
    return h.hexdigest()[:16]


def _n_frames(path: Path) -> int | None:
    """Frames of a valid trajectory, or None if the file is missing or unreadable."""
    import forcenet

    if not path.exists():
        return None
    try:
        with forcenet.open(path) as t:
            return len(t) if not t.incomplete_frames else None
    except (FileFormatError, OSError, ValueError):
        return None


def _finished(entry: dict | None, path: Path) -> bool:
    if not entry or not entry.get("done"):
        return False
    n = _n_frames(path)
    return n is not None and n == entry.get("frames") and n > 0


def _simulate(
    preset: str, seed: int, path: Path, progress: bool, threads: int | None, force: bool = False
) -> dict:
    """Run one preset to completion into ``path`` (resuming a checkpoint if there is one;
    with ``force`` replacing ``path``, which stays until the new run is complete)."""
    try:
        from sims import presets as _presets
    except ImportError as exc:  # pragma: no cover - sims ships with forcenet
        raise InputError(
            f"forcenet reproduce needs the sims package ({exc}); install "
            "forcenet with the [sims] extra"
        ) from None
    kw = {} if threads is None else {"threads": int(threads)}
    return _presets.run_preset(
        preset, seed=seed, out=path, resume=not force, force=force, progress=progress, **kw
    )


def reproduce(
    preset: str = "quick",
    out="runs/quick",
    *,
    seed: int = 1,
    html: bool = False,
    progress: bool = True,
    force: bool = False,
    threads: int | None = None,
    echo=print,
    report_options: dict | None = None,
) -> dict[str, Any]:
    """Simulate the paper's two loading paths, report on them, compare with the paper.

    Parameters
    ----------
    preset : {"quick", "paper"}
        ``quick``: N = 1000, minutes; ``paper``: N = 5000 as in the paper.
    out : path
        Output directory (created).
    seed : int
        Seed of both simulations (stored in the trajectories).
    html : bool
        Also write ``report.html`` with the figures inline.
    progress : bool
        tqdm progress bars.
    force : bool
        Redo every stage even if finished.
    threads : int, optional
        Engine threads (default: the preset's).
    echo : callable
        Where the stage messages and the claims table go (``print``; None for silence).
    report_options : dict, optional
        Fields of :class:`forcenet.report.ReportOptions` (e.g. ``{"compare": False}``).

    Returns
    -------
    dict
        ``report`` (path of report.md), ``claims`` (list of dict), ``trajectories``,
        ``stages`` (what ran and what was skipped).

    Raises
    ------
    InputError
        ``preset`` is not one of :data:`PRESETS`, ``seed`` is not an int >= 0, or
        ``out`` exists and is not a directory (checked before anything runs).
    """
    if preset not in PRESETS:
        raise InputError(f"preset must be one of {', '.join(PRESETS)}, got {preset!r}")
    if not isinstance(seed, int) or seed < 0:
        raise InputError(f"seed must be an int >= 0, got {seed!r}")
    say = echo or (lambda *a, **k: None)
    out = Path(out)
    if out.exists() and not out.is_dir():
        raise InputError(f"--out {str(out)!r} exists and is not a directory")
    StagedDir.check(out)  # a planted .current / .sets link: refused before anything runs
    make_dirs(out)  # one line naming it on a read-only file system, not [Errno 30]
    _refuse_foreign_report(out, force)
    ledger = _start_ledger(out, preset, seed, force, say)
    paths = {kind: out / f"{preset}-{kind}.gsd" for kind in KINDS}
    done_now: dict[str, str] = {}

    bar = None
    if progress:
        from forcenet._progress import progress_bar

        bar = progress_bar(
            total=len(KINDS) + 1, desc=f"reproduce {preset}", unit="stage", position=0
        )
    try:
        for kind, path in paths.items():
            if bar is not None:
                bar.set_postfix_str(f"simulate {preset}-{kind}")
            done_now[kind] = _simulation_stage(
                out, ledger, kind, path, preset, seed, progress, threads, force, say
            )
            if bar is not None:
                bar.update()
        if bar is not None:
            bar.set_postfix_str("report")
        claims, done_now["report"] = _report_stage(
            out, ledger, paths, preset, seed, html, progress, report_options, say
        )
        if bar is not None:
            bar.update()
    finally:
        if bar is not None:
            bar.close()
    say("")
    say(claims_table(claims))
    say("")
    say(f"report: {out / ('report.html' if html else 'report.md')}")
    return {
        "report": out / "report.md",
        "claims": claims,
        "trajectories": {k: str(p) for k, p in paths.items()},
        "stages": done_now,
    }


def _refuse_foreign_report(out: Path, force: bool) -> None:
    """Refuse, before anything runs, to replace a report this reproduction did not write.

    A ``report.md``, ``report.json`` or ``report.html`` in ``out`` is ours when the
    ledger records a report written there; anything else is the user's and is replaced
    only with ``force``.
    """
    from forcenet.errors import OutputExistsError

    if force:
        return
    ledger = _load_ledger(out)
    ours = ledger.get("report_written") or "report" in (ledger.get("stages") or {})
    found = [n for n in ("report.md", "report.json", "report.html") if (out / n).exists()]
    if found and not ours:
        raise OutputExistsError(
            f"{out}: holds {', '.join(found)} that forcenet reproduce did not write there; "
            "use --force to replace them, or another --out"
        )


def _start_ledger(out: Path, preset: str, seed: int, force: bool, say) -> dict:
    """The resume ledger of ``out`` (empty with ``force`` or for another preset / seed)."""
    ledger = {} if force else _load_ledger(out)
    if ledger and (ledger.get("preset"), ledger.get("seed")) != (preset, seed):
        say(
            f"{out}: earlier stages used preset {ledger.get('preset')!r} seed "
            f"{ledger.get('seed')!r}; redoing them for preset {preset!r} seed {seed}"
        )
        ledger = {}
    ledger.update({"preset": preset, "seed": seed})
    ledger.setdefault("stages", {})
    return ledger


def _simulation_stage(out, ledger, kind, path, preset, seed, progress, threads, force, say):
    """Simulate one trajectory unless the ledger says it is finished; what was done."""
    stages = ledger["stages"]
    name = f"{preset}-{kind}"
    if _finished(stages.get(kind), path):
        say(f"[skip] {name}: {path} is finished ({stages[kind]['frames']} frames)")
        return "skipped (finished trajectory)"
    say(f"[run ] {name} seed {seed} -> {path}")
    t0 = time.perf_counter()
    # --force: the old trajectory is replaced only once the new one is complete
    replace = {"force": True} if force and path.exists() else {}
    _simulate(name, seed, path, progress, threads, **replace)
    n = _n_frames(path)
    if not n:
        raise FileFormatError(f"{path}: the simulation ended without a valid trajectory")
    stages[kind] = {
        "done": True,
        "frames": n,
        "path": path.name,
        "seconds": round(time.perf_counter() - t0, 1),
    }
    stages.pop("report", None)
    _save_ledger(out, ledger)
    return f"ran ({n} frames, {stages[kind]['seconds']} s)"


def _report_stage(out, ledger, paths, preset, seed, html, progress, report_options, say):
    """Build and write the report unless it is up to date; (claims, what was done)."""
    from forcenet.report import SCHEMA, build_report, write_report

    stages = ledger["stages"]
    inputs = {p.name: _file_id(p) for p in paths.values()}
    inputs["analysis"] = _analysis_fingerprint()
    rep_entry = stages.get("report") or {}
    rj = out / "report.json"
    fresh = False
    if rep_entry.get("inputs") == inputs and rep_entry.get("html", False) >= html and rj.exists():
        try:
            fresh = json.loads(rj.read_text()).get("schema") == SCHEMA
        except ValueError:
            fresh = False
    if fresh:
        say(f"[skip] report: {rj} is up to date")
        return json.loads(rj.read_text())["claims"], "skipped (report up to date)"
    say(f"[run ] report on {', '.join(p.name for p in paths.values())}")
    rep = build_report(
        {k: p for k, p in paths.items()},
        progress=progress,
        **(report_options or {}),
        title=f"forcenet reproduction of 'Preferential growth of force "
        f"network in granular media' ({preset} presets, seed "
        f"{seed})",
    )
    claims = paper_claims(rep, preset=preset)
    rep = rep.with_claims(
        claims,
        notes=(
            f"Produced by `forcenet reproduce --preset {preset} --seed {seed}`: "
            f"{preset}-hydrostatic, {preset}-isobaric and "
            f"{preset}-isobaric-compressed simulated by forcenet's own engine (sims), "
            "then every applicable test on each trajectory.",
        ),
    )
    write_report(rep, out, html=html)
    stages["report"] = {"done": True, "inputs": inputs, "html": bool(html)}
    ledger["report_written"] = True  # kept when a rerun of a simulation drops the stage
    _save_ledger(out, ledger)
    return json.loads(rj.read_text())["claims"], "ran"
