"""Study files: a declarative TOML description of a parameter study.

A study varies one or more *factors* over *levels*, runs every level with several
*seeds* of one preset, and pools each test over the seeds of a level. Example::

    name = "jam-ratio"
    description = "Jam-to-test pressure ratio of the isobaric sample"
    preset = "quick-isobaric"
    n = 1000                       # optional: particles per member (default the preset's)
    seeds = [1, 2, 3, 4]
    metrics = ["eq6_x", "eq6_y", "elastic_share_x", "elastic_share_y"]   # optional
    prep_cache = "runs/prep-cache" # optional: shared prepared packings

    [fixed]                        # optional: overrides applied to every member
    dsigma = 10.0

    [[factor]]
    name = "jam_ratio"             # a preset override key (``forcenet simulate --set``)
    levels = [1, 2, 10, 100]       # or the member count ``n``

    [report]                       # optional: forcenet.report.ReportOptions fields
    ref_p = 200.0

A factor name is any key :func:`sims.presets.get_preset` accepts as an override (DEM
parameters such as ``mu`` or ``kt_ratio``, preparation keys such as ``jam_ratio`` or
``mu_prep``, path keys such as ``q_over_p`` or ``dsigma``, grading keys such as
``rmax``), or ``n``. The check is the preset machinery's own, so a parameter added to
``DEMParams`` is a valid factor without any change here. Several factors are crossed
(every combination is one level).

:func:`load_study` validates everything before anything runs: an unknown key, an empty
or duplicated level list, a level the engine rejects, duplicate factor names or seeds
each raise one :class:`~forcenet.errors.InputError` line naming the entry.
"""

from __future__ import annotations

import hashlib
import itertools
import json
import math
import re
import tomllib
from dataclasses import dataclass, field
from pathlib import Path

from forcenet.errors import InputError
from forcenet.workflows.study.metrics import METRICS

__all__ = ["Factor", "Level", "StudySpec", "PlannedMember", "load_study", "parse_study"]

_TOP_KEYS = {
    "name",
    "description",
    "preset",
    "n",
    "seeds",
    "metrics",
    "prep_cache",
    "fixed",
    "factor",
    "report",
    "timeout",
}
_SAFE = re.compile(r"[^A-Za-z0-9.-]+")


@dataclass(frozen=True)
class Factor:
    """One factor of a study: a preset key (or ``n``) and the values it takes.

    Parameters
    ----------
    name : str
        Override key of :func:`sims.presets.get_preset`, or ``"n"``.
    levels : tuple
        The values, in the order of the study's table and figures.
    """

    name: str
    levels: tuple


@dataclass(frozen=True)
class Level:
    """One level of a study: a value for every factor.

    Parameters
    ----------
    values : dict
        ``{factor name: value}``.
    """

    values: dict

    @property
    def label(self) -> str:
        """``"name=value"`` pairs joined by ``", "`` (the table's level column)."""
        return ", ".join(f"{k}={_show(v)}" for k, v in self.values.items())

    @property
    def tag(self) -> str:
        """File-safe form of :attr:`label`."""
        return "_".join(_SAFE.sub("-", f"{k}{_show(v)}") for k, v in self.values.items())


@dataclass(frozen=True)
class PlannedMember:
    """One simulation of a study: a level and a seed.

    Parameters
    ----------
    name : str
        File-safe member name (trajectory ``members/<name>.gsd``).
    level : int
        Index into :attr:`StudySpec.levels`.
    seed : int
    n : int or None
        Particles (None: the preset's).
    overrides : dict
        ``--set`` overrides of this member (fixed values and the level's).
    """

    name: str
    level: int
    seed: int
    n: int | None
    overrides: dict

    def to_dict(self) -> dict:
        """The result as a JSON-ready dict (nested results as dicts, arrays as lists).

        Returns
        -------
        dict
            Plain Python types only, as written to JSON files.
        """
        return {
            "name": self.name,
            "level": self.level,
            "seed": self.seed,
            "n": self.n,
            "overrides": dict(self.overrides),
        }


@dataclass(frozen=True)
class StudySpec:
    """A validated study file (see the module docstring for the format).

    Attributes
    ----------
    name, description, preset : str
    n : int or None
    seeds : tuple of int
    factors : tuple of Factor
    fixed : dict
    metrics : tuple of str
        Names in :data:`forcenet.workflows.study.metrics.METRICS`.
    prep_cache : str or None
    report : dict
        :class:`forcenet.report.ReportOptions` fields.
    timeout : float or None
        Wall-time limit per member, s.
    source : str
        The study file's text (kept with the results).
    """

    name: str
    description: str
    preset: str
    n: int | None
    seeds: tuple
    factors: tuple
    fixed: dict = field(default_factory=dict)
    metrics: tuple = tuple(METRICS)
    prep_cache: str | None = None
    report: dict = field(default_factory=dict)
    timeout: float | None = None
    source: str = ""

    @property
    def levels(self) -> list[Level]:
        """Every combination of the factors' levels, first factor slowest."""
        names = [f.name for f in self.factors]
        return [
            Level(dict(zip(names, combo)))
            for combo in itertools.product(*(f.levels for f in self.factors))
        ]

    def members(self) -> list[PlannedMember]:
        """Every (level, seed), seed-major: the first seeds of all levels run first.

        Returns
        -------
        list of PlannedMember
            ``len(seeds) * len(levels)`` members named ``<study>_<level tag>_s<seed>``;
            a level's ``n`` (if it sets one) replaces the study's, its other values
            override :attr:`fixed`.
        """
        out = []
        for seed in self.seeds:
            for k, lev in enumerate(self.levels):
                n = lev.values.get("n", self.n)
                ov = {**self.fixed, **{a: b for a, b in lev.values.items() if a != "n"}}
                name = f"{self.name}_{lev.tag}_s{seed}"
                out.append(PlannedMember(name, k, int(seed), n, ov))
        return out

    def fingerprint(self) -> str:
        """Hash of everything that decides the members (not the metrics or report).

        Returns
        -------
        str
            The first 16 hex digits of the SHA-256 of preset, n, seeds, factors and
            fixed values (as sorted-key JSON).
        """
        d = {
            "preset": self.preset,
            "n": self.n,
            "seeds": list(self.seeds),
            "factors": [[f.name, list(f.levels)] for f in self.factors],
            "fixed": self.fixed,
        }
        return hashlib.sha256(json.dumps(d, sort_keys=True).encode()).hexdigest()[:16]

    def to_dict(self) -> dict:
        """The result as a JSON-ready dict (nested results as dicts, arrays as lists).

        Returns
        -------
        dict
            Plain Python types only, as written to JSON files.
        """
        return {
            "name": self.name,
            "description": self.description,
            "preset": self.preset,
            "n": self.n,
            "seeds": list(self.seeds),
            "factors": [{"name": f.name, "levels": list(f.levels)} for f in self.factors],
            "fixed": dict(self.fixed),
            "metrics": list(self.metrics),
            "prep_cache": self.prep_cache,
            "report": dict(self.report),
            "timeout": self.timeout,
            "fingerprint": self.fingerprint(),
        }


def _show(v) -> str:
    if isinstance(v, float) and v == int(v) and abs(v) < 1e15:
        return str(int(v)) if abs(v) >= 1 else repr(v)
    return json.dumps(v) if isinstance(v, (list, dict)) else str(v)


def _scalar_ok(v) -> bool:
    if isinstance(v, bool | str):
        return True
    if isinstance(v, int | float):
        return math.isfinite(v)
    if isinstance(v, list):
        return all(_scalar_ok(x) for x in v)
    return False


def load_study(path) -> StudySpec:
    """Read and validate a TOML study file.

    Parameters
    ----------
    path : path
        The study file.

    Returns
    -------
    StudySpec

    Raises
    ------
    InputError
        One line naming the file and the bad entry.
    """
    p = Path(path)
    if not p.is_file():
        raise InputError(f"study file {str(p)!r} does not exist")
    try:
        text = p.read_text(encoding="utf-8")
    except UnicodeDecodeError as exc:
        line = p.read_bytes()[: exc.start].count(b"\n") + 1
        raise InputError(
            f"{p}:{line}: byte {exc.object[exc.start : exc.start + 1]!r} is not UTF-8 text; "
            "a TOML study file must be UTF-8"
        ) from None
    except OSError as exc:
        raise InputError(f"study file {str(p)!r} cannot be read ({exc.strerror})") from None
    return parse_study(text, source=str(p))


def parse_study(text: str, *, source: str = "<study>") -> StudySpec:
    """Validate the text of a study file (see :func:`load_study`).

    Parameters
    ----------
    text : str
        The TOML text of the study.
    source : str
        Name of the file, used as the prefix of every error message.

    Returns
    -------
    StudySpec
        The validated study (``source`` field: ``text``).

    Raises
    ------
    InputError
        The text is not TOML, has an unknown top-level entry, or a bad value: name,
        preset, n, seeds (empty, negative, duplicate), metrics, ``[fixed]``,
        ``[[factor]]`` tables (missing, unnamed, duplicate names or levels, also in
        ``[fixed]``), ``[report]`` (not valid :class:`~forcenet.report.ReportOptions`
        fields), timeout, prep_cache, a preset/override combination the loading
        presets reject, or two levels giving the same member name. The message starts
        with ``source``.

    Examples
    --------
    >>> s = parse_study('''
    ... name = "demo"
    ... preset = "quick-isobaric"
    ... seeds = [1, 2]
    ... [[factor]]
    ... name = "dsigma"
    ... levels = [5.0, 10.0]
    ... ''')
    >>> [m.name for m in s.members()]
    ['demo_dsigma5_s1', 'demo_dsigma10_s1', 'demo_dsigma5_s2', 'demo_dsigma10_s2']
    """
    try:
        doc = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise InputError(f"{source}: not a valid TOML study file: {exc}") from None

    def bad(msg):
        return InputError(f"{source}: {msg}")

    unknown = sorted(set(doc) - _TOP_KEYS)
    if unknown:
        raise bad(f"unknown entry {unknown[0]!r}; expected some of {sorted(_TOP_KEYS)}")
    name, preset, n = _header(doc, bad)
    seeds = _seeds(doc, bad)
    metrics = _metrics(doc, bad)
    fixed = doc.get("fixed", {})
    if not isinstance(fixed, dict):
        raise bad(f"[fixed] must be a table of overrides, got {fixed!r}")
    factors = _factors(doc, fixed, bad)
    report, timeout, cache = _run_options(doc, bad)
    spec = StudySpec(
        name=name,
        description=str(doc.get("description", "")),
        preset=preset,
        n=n,
        seeds=tuple(int(s) for s in seeds),
        factors=tuple(factors),
        fixed=dict(fixed),
        metrics=tuple(metrics),
        prep_cache=cache,
        report=dict(report),
        timeout=None if timeout is None else float(timeout),
        source=text,
    )
    _check_report(spec, source)
    _check_levels(spec, source)
    names = [m.name for m in spec.members()]
    if len(set(names)) != len(names):
        dupn = next(x for x in names if names.count(x) > 1)
        raise bad(f"two levels give the same member name {dupn!r}; make the levels distinct")
    return spec


def _header(doc: dict, bad) -> tuple:
    """The study's ``name``, ``preset`` and ``n``, checked."""
    name = doc.get("name")
    if not isinstance(name, str) or not re.fullmatch(r"[A-Za-z0-9_.-]+", name):
        raise bad(f"name must be a file-safe string [A-Za-z0-9_.-]+, got {name!r}")
    preset = doc.get("preset")
    if not isinstance(preset, str):
        raise bad(f"preset must be a preset name string, got {preset!r}")
    n = doc.get("n")
    if n is not None and (isinstance(n, bool) or not isinstance(n, int) or n < 2):
        raise bad(f"n must be an integer >= 2, got {n!r}")
    return name, preset, n


def _seeds(doc: dict, bad) -> list:
    """The ``seeds`` list: non-empty, integers >= 0, no duplicates."""
    seeds = doc.get("seeds")
    if not isinstance(seeds, list) or not seeds:
        raise bad(f"seeds must be a non-empty list of integers >= 0, got {seeds!r}")
    for s in seeds:
        if isinstance(s, bool) or not isinstance(s, int) or s < 0:
            raise bad(f"seed {s!r} must be an integer >= 0")
    dup = sorted({s for s in seeds if seeds.count(s) > 1})
    if dup:
        raise bad(f"duplicate seed {dup[0]!r} in seeds")
    return seeds


def _metrics(doc: dict, bad) -> list:
    """The ``metrics`` list (default: every metric), names checked."""
    metrics = doc.get("metrics", list(METRICS))
    if not isinstance(metrics, list) or not metrics:
        raise bad(f"metrics must be a non-empty list, got {metrics!r}")
    for m in metrics:
        if m not in METRICS:
            raise bad(f"unknown metric {m!r}; expected one of {list(METRICS)}")
    if len(set(metrics)) != len(metrics):
        raise bad("duplicate metric names in metrics")
    return metrics


def _factors(doc: dict, fixed: dict, bad) -> list:
    """The ``[[factor]]`` tables as :class:`Factor` objects, names and levels checked."""
    rawf = doc.get("factor")
    if not isinstance(rawf, list) or not rawf:
        raise bad("a study needs at least one [[factor]] table with name and levels")
    factors = []
    for k, f in enumerate(rawf):
        if not isinstance(f, dict) or set(f) - {"name", "levels"}:
            raise bad(f"factor {k + 1} must hold only 'name' and 'levels', got {f!r}")
        fname = f.get("name")
        if not isinstance(fname, str) or not fname:
            raise bad(f"factor {k + 1} needs a name, got {fname!r}")
        if fname in {x.name for x in factors}:
            raise bad(f"duplicate factor name {fname!r}")
        if fname in fixed:
            raise bad(f"factor {fname!r} is also set in [fixed]")
        factors.append(Factor(fname, tuple(_levels(fname, f.get("levels"), bad))))
    return factors


def _levels(fname: str, levels, bad) -> list:
    """The levels of factor ``fname``: a non-empty list of distinct scalars or lists."""
    if not isinstance(levels, list) or not levels:
        raise bad(f"factor {fname!r}: levels must be a non-empty list, got {levels!r}")
    for v in levels:
        if not _scalar_ok(v):
            raise bad(f"factor {fname!r}: level {v!r} is not a finite number/string/list")
    keys = [json.dumps(v, sort_keys=True) for v in levels]
    if len(set(keys)) != len(keys):
        dupv = next(v for v, key in zip(levels, keys) if keys.count(key) > 1)
        raise bad(f"factor {fname!r}: duplicate level {dupv!r}")
    return levels


def _run_options(doc: dict, bad) -> tuple:
    """``[report]``, ``timeout`` and ``prep_cache``, type-checked."""
    report = doc.get("report", {})
    if not isinstance(report, dict):
        raise bad(f"[report] must be a table of ReportOptions fields, got {report!r}")
    timeout = doc.get("timeout")
    if timeout is not None and not (isinstance(timeout, int | float) and timeout > 0):
        raise bad(f"timeout must be a number of seconds > 0, got {timeout!r}")
    cache = doc.get("prep_cache")
    if cache is not None and not isinstance(cache, str):
        raise bad(f"prep_cache must be a directory path string, got {cache!r}")
    return report, timeout, cache


def _check_report(spec: StudySpec, source: str) -> None:
    import dataclasses

    from forcenet.report import ReportOptions

    known = sorted(f.name for f in dataclasses.fields(ReportOptions) if f.name != "figures")
    if "figures" in spec.report:
        raise InputError(
            f"{source}: [report]: figures = {spec.report['figures']!r} cannot be set in a "
            "study (members' tests are computed without figures; `forcenet study report` "
            "draws the study's own)"
        )
    unknown = [k for k in spec.report if k not in known]
    if unknown:
        raise InputError(
            f"{source}: [report]: unknown key {unknown[0]!r}; expected one of {', '.join(known)}"
        )
    try:
        ReportOptions(**spec.report, figures=False)
    except TypeError as exc:
        raise InputError(f"{source}: [report]: {exc}") from None
    except InputError as exc:
        raise InputError(f"{source}: [report]: {exc}") from None


def _check_levels(spec: StudySpec, source: str) -> None:
    """Every level through the preset machinery (the engine's own validation)."""
    from sims.presets import get_preset

    try:
        get_preset(spec.preset, n=spec.n, overrides=dict(spec.fixed))
    except InputError as exc:
        raise InputError(f"{source}: preset {spec.preset!r} with [fixed]: {exc}") from None
    for lev in spec.levels:
        n = lev.values.get("n", spec.n)
        ov = {**spec.fixed, **{a: b for a, b in lev.values.items() if a != "n"}}
        try:
            get_preset(spec.preset, n=n, overrides=ov)
        except InputError as exc:
            raise InputError(f"{source}: level {lev.label}: {exc}") from None
