"""The sections of a rendered report, built once for both renderers.

:func:`build_document` turns a :class:`~forcenet.report.model.Report` into a list of
blocks (headings with ids, paragraphs, lists, tables, figures, claim cards) in report
order; :mod:`forcenet.report.markdown` writes them as Markdown and
:mod:`forcenet.report.html` as one HTML page, so both show the same sections, the same
table of contents and the same numbers. Text uses the few inline Markdown marks
`` `code` ``, ``**bold**``, ``*italic*`` and ``[text](#id)`` links to section ids.

Units: forces in N, lengths in m, stresses and pressures in kN/m (the paper's unit,
:data:`~forcenet.report._format.PRESSURE_UNIT`) in every table, caption and figure;
``report.json`` keeps the same numbers in SI (N/m).
"""

from __future__ import annotations

import json
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

from forcenet.report._format import (
    PRESSURE_UNIT,
    _agreement,
    _fmt_ci,
    _kn,
    _mark,
    _slug,
    fmt,
)

P = PRESSURE_UNIT


# ---------------------------------------------------------------------------------------
# blocks
# ---------------------------------------------------------------------------------------
@dataclass(frozen=True)
class Heading:
    level: int
    text: str
    id: str


@dataclass(frozen=True)
class Para:
    text: str
    cls: str = ""


@dataclass(frozen=True)
class Quote:
    text: str


@dataclass(frozen=True)
class Items:
    """A bulleted list; an item is a text or ``(text, Items)`` (a nested list)."""

    items: tuple
    cls: str = ""


@dataclass(frozen=True)
class Table:
    """A table; ``links`` gives, per row, the id its first cell links to in HTML."""

    header: tuple
    rows: tuple
    links: tuple | None = None
    cls: str = ""


@dataclass(frozen=True)
class Figure:
    file: str
    caption: str
    id: str


@dataclass(frozen=True)
class Reading:
    """One column of a claim: our number on one run, its CI and agreement."""

    label: str
    ours: object
    ci: object
    agreement: str
    verdict: str
    run: str | None


@dataclass(frozen=True)
class Card:
    id: str
    claim: str
    paper: str
    readings: tuple
    figure: str | None
    test_id: str | None


@dataclass(frozen=True)
class Cards:
    cards: tuple


# ---------------------------------------------------------------------------------------
# ids
# ---------------------------------------------------------------------------------------
def run_id(label: str) -> str:
    return f"run-{_slug(label)}"


def test_id(run: str, name: str) -> str:
    return f"test-{_slug(run)}-{_slug(name)}"


def figure_id(file: str) -> str:
    return f"fig-{_slug(Path(file).stem)}"


# ---------------------------------------------------------------------------------------
# units of the tables
# ---------------------------------------------------------------------------------------
#: Detail keys holding a pressure or stress (stored in N/m, shown in kN/m).
PRESSURE_KEYS = frozenset(("p_ref", "p_cur", "dp", "p0", "p", "sigma", "dsigma", "frame_pressure"))
#: Detail keys holding a force (N).
FORCE_KEYS = frozenset(
    ("mean_force", "f_scale", "amplitude", "intercept", "scatter_sim", "scatter_pred")
    + ("scatter_residual",)
)
_DETAIL_UNITS = {"angle_deg": "deg"}

#: Unit and meaning of the engine parameters (sims.dem.DEMParams, docs/engine.md).
PARAM_UNITS = {
    "E": ("Pa", "contact modulus, kn = E 2 r1 r2 / (r1 + r2)"),
    "kt_ratio": ("-", "tangential to normal stiffness kt / kn"),
    "mu": ("-", "Coulomb friction coefficient"),
    "density": ("kg/m^3", "particle density"),
    "inertia": ("-", "mass and inertia of a sphere or a unit-thickness disc"),
    "damping": ("-", "Cundall local non-viscous damping"),
    "viscous": ("-", "viscous normal damping, fraction of critical"),
    "dt_safety": ("-", "time step as a fraction of sqrt(min m / max kn)"),
    "skin": ("r_min", "Verlet-list skin, fraction of the smallest radius"),
    "servo_gain": ("-", "stress servo gain"),
    "max_strain_step": ("1/step", "largest cell strain increment per step"),
    "relax_method": ("-", "relaxation to equilibrium"),
    "fire_dtmax": ("dt", "largest FIRE time step, multiple of dt"),
    "fire_damping": ("-", "local damping used with FIRE"),
    "wall_mu": ("-", "friction coefficient of flat walls"),
    "overlap_limit": ("r_min", "blow-up if an overlap exceeds this fraction of the radius"),
    "velocity_limit": ("r_min/step", "blow-up if a particle moves more than this per step"),
    "check_interval": ("steps", "steps between equilibrium checks"),
    "contact_law": ("-", "contact force law"),
    "poisson": ("-", "Poisson's ratio (Hertz-Mindlin)"),
}

#: Unit and meaning of the network summary keys (docs/report-json.md).
NETWORK_UNITS = {
    "frame": ("-", "frame summarised"),
    "pressure": (P, "measured pressure of that frame"),
    "n_contacts": ("count", "contacts"),
    "mean_degree": ("-", "mean coordination z = 2M/N"),
    "mean_degree_no_rattlers": ("-", "z without rattlers (< 2 contacts)"),
    "rattler_fraction": ("-", "share of rattlers"),
    "max_degree": ("count", "largest number of contacts of a particle"),
    "mean_force": ("N", "mean contact force <f>"),
    "max_force_over_mean": ("-", "largest force / <f>"),
    "strength_cv": ("-", "coefficient of variation of the particle strengths"),
    "strong_contact_fraction": ("-", "share of contacts with f > <f>"),
    "strong_force_share": ("-", "share of the total force they carry"),
    "mean_weighted_clustering": ("-", "mean force-weighted clustering"),
    "assortativity_degree": ("-", "degree assortativity"),
    "assortativity_strength": ("-", "strength assortativity"),
    "force_chains": ("count", "force chains (Peters et al. 2005)"),
    "force_chain_particle_fraction": ("-", "share of particles in chains"),
    "force_chain_mean_length": ("particles", "mean chain length"),
}


def _detail_value(key: str, v) -> str:
    if key in PRESSURE_KEYS:
        return f"{fmt(_kn(v))} {P}"
    if key in FORCE_KEYS:
        return f"{fmt(v)} N"
    if key in _DETAIL_UNITS:
        return f"{fmt(v)} {_DETAIL_UNITS[key]}"
    return fmt(v)


def _network_unit(key: str) -> tuple[str, str]:
    if key in NETWORK_UNITS:
        return NETWORK_UNITS[key]
    if key.endswith("_frames") or key.endswith("_frame"):
        return "-", "frame index"
    if key.startswith("meso_"):
        unit = "<f>" if "persistence" in key and "bottleneck" not in key else "-"
        if key.startswith("meso_shuffled_"):
            return unit, "mesoscale measure of the force-shuffled null (docs/network-mesoscale.md)"
        return unit, "mesoscale measure (docs/network-mesoscale.md)"
    return "-", ""


# ---------------------------------------------------------------------------------------
# the document
# ---------------------------------------------------------------------------------------
#: Columns of the summary table (parsed back by the tests).
SUMMARY_COLUMNS = (
    "test",
    "run",
    "status",
    "n",
    "estimate",
    "95% CI",
    "p-value",
    "prediction",
    "agreement",
    "verdict",
)

AGREEMENT_LEGEND = (
    "\u2713 consistent: the 95% CI holds the paper's value; \u2717 differs: the 95% CI "
    "excludes it; \u2013 not tested: no interval, or no number of the paper to test "
    "(the numbers are shown all the same)."
)
INTERVALS = (
    "Every interval in this report is conditional on the packings analysed: it describes "
    "the uncertainty of an estimate over the contacts of these states, not over "
    "realizations of the protocol that made them (another seed of the same preset is "
    "another packing, whose interval need not overlap). A claim about a protocol pools "
    "seeds (`forcenet reproduce --seeds`, `forcenet ensemble`)."
)
TEST_LEGEND = (
    "\u2713 consistent: the 95% CI holds the predicted value; \u2717 differs: it "
    "excludes it; \u2013 not tested: no interval or no prediction."
)


def build_document(report) -> list:
    """The blocks of a report, in order (what both renderers write).

    Parameters
    ----------
    report : Report

    Returns
    -------
    list
        Heading, Para, Quote, Items, Table, Figure and Cards blocks.
    """
    d = report.to_dict()
    tests = d["tests"]
    ran = [t for t in tests if t["status"] != "skipped"]
    skipped = [t for t in tests if t["status"] == "skipped"]
    runs = list(d["runs"])
    captions = {f["file"]: f for f in d["figures"]}
    rest = [f for f in d["figures"] if f["test"] is None]

    B: list = [Heading(1, d["title"], "top")]
    B.append(
        Para(
            f"forcenet {d['forcenet_version']}, report schema `{d['schema']}`, created "
            f"{d['created']}. Every number below is also in `report.json` under the same "
            "name (keys documented in docs/report-json.md)."
        )
    )
    B.append(
        Para(
            f"Units: forces in N, lengths in m, stresses and pressures in {P} (the paper's "
            f"unit) in every table, caption and figure; `report.json` holds stresses in N/m "
            f"(SI): p = 0.2 {P} there reads 200."
        )
    )
    for note in d["notes"]:
        B.append(Quote(note))

    # -- claims first: what a reader of the paper opens the report for
    if d["claims"]:
        B += _claims_blocks(d["claims"], {(t["run"], t["name"]) for t in ran})
    B.append(Para(INTERVALS, cls="legend"))

    # -- contents
    toc: list = []
    if d["claims"]:
        toc.append("[The paper's claims next to our numbers](#claims)")
    toc.append("[Summary of tests](#summary)")
    if skipped:
        toc.append(f"[Tests that do not apply ({len(skipped)})](#skipped)")
    for label in runs:
        rid = run_id(label)
        sub = [f"[parameters](#{rid}-params)", f"[states](#{rid}-states)"]
        if d["network"].get(label):
            sub.append(f"[network summary](#{rid}-network)")
        if d["comparison"].get(label):
            sub.append(f"[model comparison](#{rid}-comparison)")
        toc.append((f"[Run `{label}`](#{rid})", Items((", ".join(sub),))))
    if ran:
        sub = []
        for label in runs:
            mine = [t for t in ran if t["run"] == label]
            if mine:
                links = ", ".join(f"[`{t['name']}`](#{test_id(label, t['name'])})" for t in mine)
                sub.append(f"[run `{label}`](#tests-{_slug(label)}): {links}")
        toc.append(("[Tests](#tests)", Items(tuple(sub))))
    if rest:
        sub = [
            f"[run `{label}`](#figures-{_slug(label)})"
            for label in runs
            if any(f["run"] == label for f in rest)
        ]
        toc.append(("[Further figures](#figures)", Items((", ".join(sub),))))
    B += [Heading(2, "Contents", "contents"), Items(tuple(toc), cls="toc")]

    # -- summary and skipped
    B.append(Heading(2, "Summary of tests", "summary"))
    B.append(
        Para(
            "The tests that ran; each links to its section. " + TEST_LEGEND,
            cls="legend",
        )
    )
    B.append(
        Table(
            SUMMARY_COLUMNS,
            tuple(_summary_row(t) for t in ran),
            links=tuple(test_id(t["run"], t["name"]) for t in ran),
            cls="summary",
        )
    )
    if skipped:
        B.append(Heading(2, "Tests that do not apply", "skipped"))
        B.append(
            Para(
                "Tests that do not apply to these trajectories (skipped, with the reason; "
                "they have no section below):"
            )
        )
        B.append(
            Table(
                ("test", "run", "reason"),
                tuple((t["name"], t["run"], t["reason"]) for t in skipped),
            )
        )

    # -- runs
    for label, run in d["runs"].items():
        B += _run_blocks(label, run)
        B += _network_blocks(label, d["network"].get(label))
        B += _comparison_blocks(label, d["comparison"].get(label))

    # -- tests
    if ran:
        B.append(Heading(2, "Tests", "tests"))
        k = 0
        for label in runs:
            mine = [t for t in ran if t["run"] == label]
            if not mine:
                continue
            B.append(Heading(3, f"Tests on run `{label}`", f"tests-{_slug(label)}"))
            for t in mine:
                k += 1
                B += _test_blocks(t, k, captions, report)

    # -- further figures
    if rest:
        B.append(Heading(2, "Further figures", "figures"))
        for label in runs:
            mine = [f for f in rest if f["run"] == label]
            if not mine:
                continue
            B.append(Heading(3, f"Figures of run `{label}`", f"figures-{_slug(label)}"))
            for f in mine:
                B.append(Figure(f["file"], f"Run `{label}`: {f['caption']}", figure_id(f["file"])))
    return B


def test_agreement(t: Mapping) -> str:
    """Agreement of a test (``to_dict`` form) with its prediction, on the unrounded CI
    where the test keeps it (a rounded bound can touch the prediction it excludes)."""
    ci = (t.get("exact") or {}).get("ci") or t["ci"]
    return _agreement(ci, t["prediction"])


def _summary_row(t: Mapping) -> tuple:
    return (
        t["name"],
        t["run"],
        t["status"],
        fmt(t["n"]),
        fmt(t["estimate"]),
        _fmt_ci(t["ci"]),
        fmt(t["p_value"]),
        fmt(t["prediction"]),
        _mark(test_agreement(t)) if t["status"] == "ok" else "error",
        t["verdict"],
    )


def _claims_blocks(claims: Sequence[Mapping], ran: set) -> list:
    B = [Heading(2, "The paper's claims next to our numbers", "claims")]
    first = next((c for c in claims if "reading_1" in c), None)
    if first is not None:
        B.append(Para("Two readings of the paper's isobaric preparation:"))
        B.append(
            Items(
                tuple(
                    f"reading {k}: {first[f'reading_{k}']}"
                    for k in ("1", "2")
                    if f"reading_{k}" in first
                )
            )
        )
    B.append(Para(AGREEMENT_LEGEND, cls="legend"))
    cards = []
    for k, c in enumerate(claims, 1):
        readings = [
            Reading(
                "reading 1" if first is not None and "ours_2" in c else "ours",
                c.get("ours"),
                c.get("ci"),
                c.get("agreement") or "not_tested",
                c.get("verdict", ""),
                c.get("run"),
            )
        ]
        if "ours_2" in c:
            readings.append(
                Reading(
                    "reading 2",
                    c.get("ours_2"),
                    c.get("ci_2"),
                    c.get("agreement_2") or "not_tested",
                    c.get("verdict_2", ""),
                    c.get("run_2"),
                )
            )
        test = c.get("test")
        cards.append(
            Card(
                id=f"claim-{k}",
                claim=c["claim"],
                paper=c["paper"],
                readings=tuple(readings),
                figure=c.get("figure"),
                test_id=(
                    test_id(c["run"], test)
                    if (c.get("run"), test) in ran
                    else ("skipped" if test else None)
                ),
            )
        )
    B.append(Cards(tuple(cards)))
    return B


def _run_blocks(label: str, run: Mapping) -> list:
    rid = run_id(label)
    por = run["porosity"]
    coord = run["coordination"]
    box = run.get("box") or {}
    kv = [
        ("source", f"`{run['source']}`"),
        ("engine", run["engine"]),
        ("preset", run.get("preset") or "n/a"),
        ("protocol", run.get("protocol") or "n/a"),
        ("seed", fmt(run.get("seed"))),
        ("N (particles)", fmt(run["n_particles"])),
        ("frames (states)", fmt(run["n_frames"])),
    ]
    if box.get("Lx") is not None:
        kv.append(
            ("cell Lx x Ly (first state)", f"{fmt(box.get('Lx'))} m x {fmt(box.get('Ly'))} m")
        )
    kv += [
        ("porosity reached (first state)", fmt(por["reached"])),
        ("porosity target", fmt(por["target"])),
        ("porosity note", por.get("note") or "n/a"),
        ("coordination z (first state, all particles)", fmt(coord["with_rattlers"])),
        ("coordination z (first state, rattlers removed)", fmt(coord["without_rattlers"])),
    ]
    crit = run.get("equilibrium_criterion") or {}
    if crit:
        kv.append(("equilibrium criterion", ", ".join(f"{k} = {fmt(v)}" for k, v in crit.items())))
    B = [Heading(2, f"Run `{label}`", rid), Table(("quantity", "value"), tuple(kv))]
    params = run.get("params") or {}
    B.append(Heading(3, f"Parameters of run `{label}`", f"{rid}-params"))
    if params:
        B.append(
            Table(
                ("parameter", "value", "unit", "meaning"),
                tuple(
                    (
                        k,
                        json.dumps(v) if isinstance(v, (list, dict)) else fmt(v),
                        PARAM_UNITS.get(k, ("n/a", ""))[0],
                        PARAM_UNITS.get(k, ("", "not documented by the engine"))[1],
                    )
                    for k, v in params.items()
                ),
            )
        )
    else:
        B.append(Para("No engine parameters recorded in the trajectory."))
    B.append(Heading(3, f"States of run `{label}`", f"{rid}-states"))
    B.append(
        Para(
            f"Measured stresses in {P}, compression positive; q/p = (sigma_yy - sigma_xx) / "
            "(sigma_xx + sigma_yy); sliding: share of contacts at the Coulomb limit; "
            "unbalanced ratio and stress error (relative) against the equilibrium criterion."
        )
    )
    hdr = (
        "frame",
        "kind",
        f"p ({P})",
        f"sigma_xx ({P})",
        f"sigma_yy ({P})",
        "q/p",
        "contacts",
        "sliding",
        "z",
        "z (no rattlers)",
        "porosity",
        "unbalanced ratio",
        "stress error",
        "steps",
        "stage",
        "equilibrium",
    )
    rows = tuple(
        (
            fmt(r["frame"]),
            r["kind"],
            fmt(_kn(r["pressure"])),
            fmt(_kn(r["sigma_xx"])),
            fmt(_kn(r["sigma_yy"])),
            fmt(r["q_over_p"]),
            fmt(r["n_contacts"]),
            fmt(r["sliding_fraction"]),
            fmt(r["z"]),
            fmt(r["z_no_rattlers"]),
            fmt(r["porosity"]),
            fmt(r["unbalanced_ratio"]),
            fmt(r["stress_error"]),
            fmt(r["steps"]),
            r.get("stage") or "n/a",
            fmt(r["equilibrium_reached"]),
        )
        for r in run["states"]
    )
    B.append(Table(hdr, rows, cls="states"))
    return B


def _network_blocks(label: str, net: Mapping | None) -> list:
    if not net:
        return []
    rid = run_id(label)
    rows = []
    for k, v in net.items():
        if isinstance(v, (list, dict)):
            continue
        unit, meaning = _network_unit(k)
        val = fmt(_kn(v)) if unit == P else fmt(v)
        rows.append((k, val, unit, meaning))
    return [
        Heading(
            3,
            f"Network summary of run `{label}` (frame {net.get('frame', 'n/a')})",
            f"{rid}-network",
        ),
        Table(("quantity", "value", "unit", "meaning"), tuple(rows)),
    ]


_COMPARISON_HEADERS = {
    "system": "system",
    "n_events": "events",
    "alpha_k": "alpha_k",
    "alpha_k_ci": "alpha_k 95% CI",
    "growth_slope": "growth slope",
    "growth_slope_ci": "growth slope 95% CI",
    "gini_first": "Gini, first",
    "gini_last": "Gini, last",
    "cv_first": "CV, first",
    "cv_last": "CV, last",
    "tail": "tail",
}


def _comparison_blocks(label: str, cmp_: Mapping | None) -> list:
    if not cmp_:
        return []
    B = [Heading(3, f"Model comparison of run `{label}`", f"{run_id(label)}-comparison")]
    if "skipped" in cmp_:
        return B + [Para(f"Not computed: {cmp_['skipped']}")]
    B.append(
        Para(
            "The same statistics on the contact network and on generative models sized "
            "like it (forcenet.network.comparison), all dimensionless: attachment exponent "
            "alpha_k, growth slope of df on f dp/p, Gini and CV of v/<v> at the first and "
            "last stage, tail type."
        )
    )
    cols = cmp_["columns"]
    B.append(
        Table(
            tuple(_COMPARISON_HEADERS.get(c, c) for c in cols),
            tuple(
                tuple(_fmt_ci(r.get(c)) if c.endswith("_ci") else fmt(r.get(c)) for c in cols)
                for r in cmp_["rows"]
            ),
            cls="num",
        )
    )
    notes = [f"{r['system']}: {r['note']}" for r in cmp_["rows"] if r.get("note")]
    if notes:
        B.append(Items(tuple(notes)))
    return B


#: A test without a figure of its own points at the figure of this test (same run).
FIGURE_OF = {
    "growth_kernel": "hydrostatic_growth",
    "strength_growth": "hydrostatic_growth",
    "elastic_response": "hydrostatic_growth",
    "persisting_fraction": "hydrostatic_collapse",
    "deviatoric_growth_y": "deviatoric_growth_x",
    "elastic_response_x": "deviatoric_growth_x",
    "elastic_response_y": "deviatoric_growth_x",
    "force_tail_shape": "force_tail",
}


def _test_blocks(t: Mapping, k: int, captions: Mapping, report) -> list:
    B = [Heading(4, f"{k}. {t['title']} (`{t['name']}`)", test_id(t["run"], t["name"]))]
    items = [
        f"**Run**: [`{t['run']}`](#{run_id(t['run'])})",
        f"**Hypothesis**: {t['hypothesis']}",
        f"**Equation**: `{t['equation']}`",
        f"**Method**: {t['method']}",
    ]
    if t["status"] != "ok":
        items.append(f"**Status**: {t['status']}; reason: {t['reason']}")
        if t.get("paper"):
            items.append(f"**Paper**: {t['paper']}")
        return B + [Items(tuple(items))]
    if t["frames"]:
        items.append(f"**Frames**: {', '.join(str(f) for f in t['frames'])}")
    if t.get("parameter"):
        items.append(f"**Estimated**: {t['parameter']}" + (f" ({t['unit']})" if t["unit"] else ""))
    B.append(Items(tuple(items)))
    B.append(
        Table(
            ("n", "estimate", "95% CI", "p-value", "prediction", "agreement", "verdict"),
            (
                (
                    fmt(t["n"]),
                    fmt(t["estimate"]),
                    _fmt_ci(t["ci"]),
                    fmt(t["p_value"]),
                    fmt(t["prediction"]),
                    _mark(test_agreement(t)),
                    t["verdict"],
                ),
            ),
            cls="summary",
        )
    )
    if t.get("paper"):
        B.append(Para(f"Paper: {t['paper']}"))
    det = {a: v for a, v in t["details"].items() if not isinstance(v, (list, dict))}
    if det:
        B.append(
            Para("Details: " + "; ".join(f"{a} = {_detail_value(a, v)}" for a, v in det.items()))
        )
    if t["caveats"]:
        B += [Para("Caveats:"), Items(tuple(t["caveats"]))]
    for f in t["figures"]:
        cap = captions.get(f, {}).get("caption") or t["name"]
        B.append(Figure(f, f"Run `{t['run']}`: {cap}", figure_id(f)))
    if not t["figures"] and t["name"] in FIGURE_OF:
        other = FIGURE_OF[t["name"]]
        try:
            o = report.test(other, t["run"])
        except KeyError:
            o = None
        if o is not None and o.figures:
            B.append(
                Para(
                    f"Figure: [{o.figures[0]}](#{figure_id(o.figures[0])}), in the section of "
                    f"[`{other}`](#{test_id(t['run'], other)})."
                )
            )
    return B
