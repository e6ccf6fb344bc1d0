"""The rendered report read at a glance: claim marks, contents, one skipped list, units,
captions naming their run; and the figures' labels, ticks and legends."""

from __future__ import annotations

import json
import os
import re

import pytest

os.environ.setdefault("MPLBACKEND", "Agg")

from forcenet import report as R  # noqa: E402
from forcenet.io.synthetic import make_packing, make_scaled_trajectory, scaled_sequence  # noqa: E402
from forcenet.report._format import _kn, fmt  # noqa: E402
from forcenet.workflows.reproduce import paper_claims  # noqa: E402


@pytest.fixture(scope="module")
def written(tmp_path_factory):
    hydro = make_scaled_trajectory(
        [10.0, 200.0, 210.0, 300.0, 500.0, 1000.0], n=300, noise=0.03, seed=4
    )
    s = make_packing(300, seed=5, pressure=1000.0)
    iso = scaled_sequence(
        s, [(1000.0, 1000.0), (950.0, 1050.0), (900.0, 1100.0), (890.0, 1110.0)], noise=0.02, rng=1
    )
    rep = R.build_report({"hydrostatic": hydro, "isobaric": iso}, attachment=False, compare=False)
    rep = rep.with_claims(paper_claims(rep))
    out = tmp_path_factory.mktemp("layout")
    R.write_report(rep, out, html=True, dpi=60)  # small figures: quick to draw
    d = json.loads((out / "report.json").read_text())
    return rep, out, d, (out / "report.md").read_text(), (out / "report.html").read_text()


def test_claims_carry_an_agreement_and_a_figure(written):
    rep, out, d, md, html = written
    claims = d["claims"]
    assert len(claims) == len(rep.claims) >= 9
    for c in claims:
        assert c["agreement"] in ("consistent", "differs", "not_tested")
        t = next((t for t in d["tests"] if t["name"] == c["test"] and t["run"] == c["run"]), None)
        if t is None or t["status"] != "ok" or c["ci"] is None or t["prediction"] is None:
            assert c["agreement"] == "not_tested", c
        else:
            lo, hi = t["exact"]["ci"]
            inside = lo <= t["prediction"] <= hi
            assert c["agreement"] == ("consistent" if inside else "differs"), c
        if c["figure"] is not None:
            assert (out / c["figure"]).is_file()
    eq4 = next(c for c in claims if c["test"] == "hydrostatic_growth")
    assert eq4["figure"] == "hydrostatic_fig2_hydrostatic_growth.png"
    # a claim with no CI (porosity) is not tested, and shown so
    por = [c for c in claims if c["test"] is None]
    assert por and all(c["agreement"] == "not_tested" for c in por)
    # the Markdown claims table: one mark per claim with its words
    rows = [ln for ln in md.splitlines() if ln.startswith("| Eq. 4 slope")]
    assert len(rows) == 1 and re.search(r"\| (\u2713 consistent|\u2717 differs) \|", rows[0])


def test_agreement_uses_the_unrounded_interval():
    """A CI whose rounded bound touches the prediction it excludes is 'differs'."""
    t = R.HypothesisTest(
        name="x", title="x", hypothesis="", equation="", method="", estimate=0.9973,
        ci=(0.9947, 1.0), prediction=1.0, exact={"estimate": 0.9973, "ci": (0.99468, 0.99996)},
    )  # fmt: skip
    rep = R.Report(title="t", runs=(), tests=(t,))
    rep = rep.with_claims([{"claim": "c", "paper": "1", "ours": 0.9973, "ci": [0.9947, 1.0],
                            "test": "x", "run": "run", "verdict": ""}])  # fmt: skip
    assert rep.to_dict()["claims"][0]["agreement"] == "differs"
    row = next(ln for ln in rep.to_markdown().splitlines() if ln.startswith("| x |"))
    assert "\u2717 differs" in row


def test_every_link_of_the_markdown_has_its_anchor(written):
    _, _, _, md, html = written
    ids = set(re.findall(r'<a id="([^"]+)"></a>', md))
    links = set(re.findall(r"\]\(#([^)]+)\)", md))
    assert len(ids) >= 20 and len(links) >= 20
    assert links <= ids, links - ids
    assert "## Contents" in md and "<nav class='toc'>" in html
    html_ids = set(re.findall(r" id='([^']+)'", html))
    assert set(re.findall(r"href='#([^']+)'", html)) <= html_ids
    assert ids <= html_ids  # the same anchors in both


def test_skipped_tests_are_one_list_not_sections(written):
    from forcenet.report._document import test_id

    _, _, d, md, _ = written
    skipped = [t for t in d["tests"] if t["status"] == "skipped"]
    ran = [t for t in d["tests"] if t["status"] != "skipped"]
    assert skipped and ran
    # one list, a row per skipped test with its reason
    assert md.count("## Tests that do not apply") == 1
    for t in skipped:
        assert f"| {t['name']} | {t['run']} | {t['reason']} |" in md
    # a section for each test that ran, none for a skipped one
    sections = re.findall(r'<a id="(test-[^"]+)"></a>\n\n#### \d+\. ', md)
    assert sections == [test_id(t["run"], t["name"]) for t in ran]
    assert "skipped; reason" not in md


def test_tables_carry_units_and_one_pressure_unit(written):
    _, _, d, md, _ = written
    assert "| E |" not in md or re.search(r"\| E \| [^|]+ \| Pa \|", md)
    assert re.search(r"\| mean_force \| [^|]+ \| N \|", md)
    net = d["network"]["hydrostatic"]
    assert f"| pressure | {fmt(_kn(net['pressure']))} | kN/m |" in md
    assert "| frame | kind | p (kN/m) | sigma_xx (kN/m) | sigma_yy (kN/m) |" in md
    eq4 = next(t for t in d["tests"] if t["name"] == "hydrostatic_growth")
    assert f"p_ref = {fmt(_kn(eq4['details']['p_ref']))} kN/m" in md
    assert " N/m" not in md.replace("in N/m (SI)", "")  # kN/m only, except the JSON note


def test_further_figures_name_their_run(written):
    _, _, d, md, _ = written
    rest = [f for f in d["figures"] if f["test"] is None]
    assert rest
    for f in rest:
        assert f"*Run `{f['run']}`: {f['caption']}*" in md


# ---------------------------------------------------------------------------------------
# figures
# ---------------------------------------------------------------------------------------
def test_states_figure_has_integer_frame_ticks_and_legends_off_the_data(written):
    import matplotlib.pyplot as plt

    from forcenet import plot

    _, _, d, _, _ = written
    axes = plot.report_states(d["runs"]["isobaric"])
    axes[-1].figure.canvas.draw()
    ticks = [
        t for t in axes[-1].get_xticks() if axes[-1].get_xlim()[0] <= t <= axes[-1].get_xlim()[1]
    ]
    assert ticks and all(float(t).is_integer() for t in ticks), ticks
    for ax in axes:
        leg = ax.get_legend()
        # anchored above the panel: its box starts at or above the top of the axes
        assert leg.get_window_extent().y0 >= ax.get_window_extent().y1 - 1
    plt.close("all")


def test_tails_figure_has_one_legend_beside_the_panels():
    import matplotlib.pyplot as plt

    from forcenet import plot
    from forcenet.tails import analyze_tails

    s = make_packing(400, seed=3, pressure=200.0)
    res = analyze_tails(s.contacts.magnitude("total"))
    fig = plot.tails_figure(res)
    fig.canvas.draw()
    assert all(a.get_legend() is None for a in fig.axes)
    assert len(fig.legends) == 1
    box = fig.legends[0].get_window_extent()
    assert all(box.x0 >= a.get_window_extent().x1 - 1 for a in fig.axes)
    plt.close(fig)


def test_study_panels_label_both_axes_in_words():
    import matplotlib.pyplot as plt

    from forcenet.plot.study import study_metric

    rows = [
        {"metric": "eq6_y", "level": f"jam_ratio={v}", "level_index": k, "jam_ratio": v,
         "estimate": 0.8 + 0.05 * k, "ci_lo": 0.75 + 0.05 * k, "ci_hi": 0.85 + 0.05 * k,
         "values": [0.8 + 0.05 * k], "prediction": 1.0}
        for k, v in enumerate([1, 2, 10, 100])
    ]  # fmt: skip
    ax = study_metric(rows, ["jam_ratio"], title="Eq. 6 slope, y")
    assert ax.get_xlabel() == "jam ratio p_test / p_jam"
    assert "slope" in ax.get_ylabel()
    assert [t.get_text() for t in ax.get_xticklabels()] == ["1", "2", "10", "100"]
    plt.close("all")


def test_mesoscale_series_panels_have_y_labels_and_integer_frames():
    import matplotlib.pyplot as plt

    from forcenet.network.series import network_series
    from forcenet.plot import mesoscale

    hydro = make_scaled_trajectory([200.0, 210.0, 300.0], n=120, noise=0.03, seed=2)
    ser = network_series(hydro, n_shuffles=1, rng=0)
    fig = mesoscale.network_series(ser)
    fig.canvas.draw()
    main = fig.axes[:6]
    assert all(a.get_ylabel() for a in main), [a.get_title() for a in main if not a.get_ylabel()]
    for a in main:
        lo, hi = a.get_xlim()
        assert all(float(t).is_integer() for t in a.get_xticks() if lo <= t <= hi)
    plt.close(fig)
