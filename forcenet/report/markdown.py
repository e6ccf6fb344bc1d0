"""Rendering a report as Markdown (``report.md``): summary, run sections, tests.

Renders :meth:`Report.to_dict`, so every number shown is the one in ``report.json``.
"""

from __future__ import annotations

import json
from collections.abc import Mapping, Sequence
from pathlib import Path

from forcenet.report._format import _fmt_ci, fmt


# ---------------------------------------------------------------------------------------
# Markdown
# ---------------------------------------------------------------------------------------
def _md_escape(text: str) -> str:
    return str(text).replace("|", "\\|").replace("\n", " ")


def _table(header: Sequence[str], rows: Sequence[Sequence]) -> list[str]:
    out = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    for r in rows:
        out.append("| " + " | ".join(_md_escape(x) for x in r) + " |")
    return out


#: Columns of the summary table of report.md (parsed back by the tests).
SUMMARY_COLUMNS = (
    "test",
    "run",
    "status",
    "n",
    "estimate",
    "95% CI",
    "p-value",
    "prediction",
    "verdict",
)


def _summary_rows(report) -> list[list[str]]:
    """Rows of the summary table: the tests that ran (status ok or error)."""
    rows = []
    for t in report.tests:
        if t.status == "skipped":
            continue
        d = t.to_dict()
        rows.append(
            [
                d["name"],
                d["run"],
                d["status"],
                fmt(d["n"]),
                fmt(d["estimate"]),
                _fmt_ci(d["ci"]),
                fmt(d["p_value"]),
                fmt(d["prediction"]),
                d["verdict"],
            ]
        )
    return rows


def _run_md(run: Mapping) -> list[str]:
    L = []
    por = run["porosity"]
    coord = run["coordination"]
    kv = [
        ("source", run["source"]),
        ("engine", run["engine"]),
        ("preset", run.get("preset") or "n/a"),
        ("protocol", run.get("protocol") or "n/a"),
        ("seed", fmt(run.get("seed"))),
        ("N (particles)", fmt(run["n_particles"])),
        ("frames (states)", fmt(run["n_frames"])),
        ("porosity reached (first state)", fmt(por["reached"])),
        ("porosity target", fmt(por["target"])),
        ("porosity note", por.get("note") or "n/a"),
        ("coordination z (first state, all particles)", fmt(coord["with_rattlers"])),
        ("coordination z (first state, rattlers removed)", fmt(coord["without_rattlers"])),
    ]
    crit = run.get("equilibrium_criterion") or {}
    if crit:
        kv.append(("equilibrium criterion", ", ".join(f"{k} = {fmt(v)}" for k, v in crit.items())))
    L += _table(["quantity", "value"], kv)
    params = run.get("params") or {}
    if params:
        L += ["", "Parameters:", ""]
        L += _table(
            ["parameter", "value"],
            [
                (k, json.dumps(v) if isinstance(v, (list, dict)) else fmt(v))
                for k, v in params.items()
            ],
        )
    L += ["", "States (measured stress in N/m, compression positive):", ""]
    hdr = [
        "frame",
        "kind",
        "p",
        "sigma_xx",
        "sigma_yy",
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
    ]
    rows = []
    for r in run["states"]:
        rows.append(
            [
                fmt(r["frame"]),
                r["kind"],
                fmt(r["pressure"]),
                fmt(r["sigma_xx"]),
                fmt(r["sigma_yy"]),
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
            ]
        )
    L += _table(hdr, rows)
    return L


def _test_md(t: Mapping, k: int) -> list[str]:
    L = [f"### {k}. {t['title']} (`{t['name']}`, run `{t['run']}`)", ""]
    L.append(f"- **Hypothesis**: {t['hypothesis']}")
    L.append(f"- **Equation**: `{t['equation']}`")
    L.append(f"- **Method**: {t['method']}")
    if t["status"] != "ok":
        L.append(f"- **Status**: {t['status']}; reason: {t['reason']}")
        if t.get("paper"):
            L.append(f"- **Paper**: {t['paper']}")
        return L + [""]
    if t["frames"]:
        L.append(f"- **Frames**: {', '.join(str(f) for f in t['frames'])}")
    if t.get("parameter"):
        L.append(f"- **Estimated**: {t['parameter']}" + (f" ({t['unit']})" if t["unit"] else ""))
    L.append("")
    L += _table(
        ["n", "estimate", "95% CI", "p-value", "prediction", "verdict"],
        [
            [
                fmt(t["n"]),
                fmt(t["estimate"]),
                _fmt_ci(t["ci"]),
                fmt(t["p_value"]),
                fmt(t["prediction"]),
                t["verdict"],
            ]
        ],
    )
    if t.get("paper"):
        L += ["", f"Paper: {t['paper']}"]
    det = {k: v for k, v in t["details"].items() if not isinstance(v, (list, dict))}
    if det:
        L += [
            "",
            "Details: "
            + "; ".join(f"{k} = {fmt(v)}{_DETAIL_UNITS.get(k, '')}" for k, v in det.items()),
        ]
    if t["caveats"]:
        L += ["", "Caveats:", ""] + [f"- {c}" for c in t["caveats"]]
    for f in t["figures"]:
        L += ["", f"![{t['name']}]({f})"]
    return L + [""]


#: Units shown after detail values in report.md (the JSON holds SI numbers, no units).
_DETAIL_UNITS = {
    k: " N/m" for k in ("p_ref", "p_cur", "dp", "p0", "p", "sigma", "dsigma", "frame_pressure")
}
_DETAIL_UNITS.update(
    {"mean_force": " N", "angle_deg": " deg", "f_scale": " N", "amplitude": " N", "intercept": " N"}
)
_DETAIL_UNITS.update({k: " N" for k in ("scatter_sim", "scatter_pred", "scatter_residual")})


def render_markdown(report) -> str:
    """The Markdown text of a report (what :meth:`Report.to_markdown` returns).

    Parameters
    ----------
    report : Report
        A built report (:func:`forcenet.report.build_report`).

    Returns
    -------
    str
        Markdown: claims table, summary table, run sections, one section per test.
    """
    d = report.to_dict()
    L = _header_md(d)
    L += _claims_md(d["claims"])
    L += _summary_md(report, d["tests"])
    for label, run in d["runs"].items():
        L += [f"## Run `{label}`", ""] + _run_md(run) + [""]
        L += _network_md(label, d["network"].get(label))
        L += _comparison_md(label, d["comparison"].get(label))
    L += ["## Tests", ""]
    for k, t in enumerate(d["tests"], 1):
        L += _test_md(t, k)
    rest = [f for f in d["figures"] if f["test"] is None]
    if rest:
        L += ["## Further figures", ""]
        for f in rest:
            L += [f"![{Path(f['file']).stem}]({f['file']})", "", f"*{f['caption']}*", ""]
    return "\n".join(L).rstrip() + "\n"


def _header_md(d: Mapping) -> list[str]:
    """Title, provenance line and notes of the report."""
    L = [
        f"# {d['title']}",
        "",
        f"forcenet {d['forcenet_version']}, report schema `{d['schema']}`, created "
        f"{d['created']}. Every number below is also in `report.json` under the same "
        f"name (keys documented in docs/report-json.md).",
        "",
        "Every interval in this report is conditional on the packings analysed: it "
        "describes the uncertainty of an estimate over the contacts of these states, not "
        "over realizations of the protocol that made them (another seed of the same "
        "preset is another packing, whose interval need not overlap). A claim about a "
        "protocol pools seeds (`forcenet reproduce --seeds`, `forcenet ensemble`).",
        "",
    ]
    for note in d["notes"]:
        L += [f"> {note}", ""]
    return L


def _claims_md(claims: Sequence[Mapping]) -> list[str]:
    """The paper's claims next to our numbers (one or two readings); empty if none."""
    if claims and any("ours_2" in c for c in claims):
        # two readings of the isobaric preparation side by side (forcenet reproduce)
        first = next((c for c in claims if "reading_1" in c), {})
        L = ["## The paper's claims next to our numbers", ""]
        L += ["Two readings of the paper's isobaric preparation:", ""]
        for key in ("1", "2"):
            if f"reading_{key}" in first:
                L += [f"- reading {key}: {first[f'reading_{key}']}"]
        L.append("")
        L += _table(
            [
                "claim",
                "paper",
                "ours, reading 1",
                "95% CI",
                "ours, reading 2",
                "95% CI",
                "verdict (reading 1; reading 2)",
            ],
            [
                [
                    c["claim"],
                    c["paper"],
                    fmt(c.get("ours")),
                    _fmt_ci(c.get("ci")),
                    fmt(c.get("ours_2")) if "ours_2" in c else "-",
                    _fmt_ci(c.get("ci_2")) if "ours_2" in c else "-",
                    c.get("verdict", "")
                    + (f"; reading 2: {c['verdict_2']}" if c.get("verdict_2") else ""),
                ]
                for c in claims
            ],
        )
        L.append("")
        return L
    if claims:
        L = ["## The paper's claims next to our numbers", ""]
        L += _table(
            ["claim", "paper", "ours", "95% CI", "verdict"],
            [
                [
                    c["claim"],
                    c["paper"],
                    fmt(c.get("ours")),
                    _fmt_ci(c.get("ci")),
                    c.get("verdict", ""),
                ]
                for c in claims
            ],
        )
        L.append("")
        return L
    return []


def _summary_md(report, tests: Sequence[Mapping]) -> list[str]:
    """Summary table of the tests that ran, then the list of skipped ones."""
    L = ["## Summary of tests", ""]
    L += _table(SUMMARY_COLUMNS, _summary_rows(report))
    L.append("")
    skipped = [t for t in tests if t["status"] == "skipped"]
    if skipped:
        L += ["Tests that do not apply to these trajectories:", ""]
        L += _table(
            ["test", "run", "reason"], [[t["name"], t["run"], t["reason"]] for t in skipped]
        )
        L.append("")
    return L


def _network_md(label: str, net: Mapping | None) -> list[str]:
    """Network summary table of one run; empty if there is none."""
    if not net:
        return []
    L = [f"### Network summary of run `{label}` (frame {net.get('frame', 'n/a')})", ""]
    L += _table(
        ["quantity", "value"],
        [(k, fmt(v)) for k, v in net.items() if not isinstance(v, (list, dict))],
    )
    L.append("")
    return L


def _comparison_md(label: str, cmp_: Mapping | None) -> list[str]:
    """Model comparison table of one run (or why it was not computed); empty if none."""
    if not cmp_:
        return []
    L = [f"### Model comparison of run `{label}`", ""]
    if "skipped" in cmp_:
        return L + [f"Not computed: {cmp_['skipped']}", ""]
    L += [
        "The same statistics on the contact network and on generative models "
        "sized like it (forcenet.network.comparison): attachment exponent "
        "alpha_k, growth slope of df on f dp/p, Gini and CV of v/<v> at the "
        "first and last "
        "stage, tail type.",
        "",
    ]
    cols = cmp_["columns"]
    L += _table(
        cols,
        [
            [_fmt_ci(r.get(c)) if c.endswith("_ci") else fmt(r.get(c)) for c in cols]
            for r in cmp_["rows"]
        ],
    )
    notes = [f"{r['system']}: {r['note']}" for r in cmp_["rows"] if r.get("note")]
    if notes:
        L += [""] + [f"- {n}" for n in notes]
    L.append("")
    return L
