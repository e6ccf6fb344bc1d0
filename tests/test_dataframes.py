"""Tables and notebook display: to_dataframe(), short reprs, _repr_html_.

pandas is not a core dependency: every ``to_dataframe()`` imports it when called and,
without it, fails with one line naming ``pip install pandas``.
"""

from __future__ import annotations

import builtins
import json
from pathlib import Path

import numpy as np
import pytest

import forcenet
from forcenet import datasets, growth
from forcenet.core import ContactSet, Snapshot
from forcenet.errors import InputError
from forcenet.workflows.study import StudyTable

pd = pytest.importorskip("pandas")  # in the test and notebook extras

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def traj():
    with datasets.open_dataset("quick-hydrostatic") as t:
        yield t


@pytest.fixture(scope="module")
def eq4(traj):
    return growth.hydrostatic_growth(traj[2], traj[3])


def test_contacts_dataframe_splits_two_column_arrays(traj):
    snap = traj[2]
    c = snap.contacts
    df = c.to_dataframe()
    assert len(df) == len(c)
    for name in ("normal", "branch", "image", "point"):
        a = getattr(c, name)
        np.testing.assert_array_equal(df[f"{name}_x"], a[:, 0])
        np.testing.assert_array_equal(df[f"{name}_y"], a[:, 1])
    for name in ("i", "j", "fn", "ft", "overlap", "sliding", "spring"):
        np.testing.assert_array_equal(df[name], getattr(c, name))
    np.testing.assert_array_equal(df["f"], c.magnitude())
    # what failed before: a DataFrame straight from the arrays
    with pytest.raises(ValueError):
        pd.DataFrame(c.arrays())


def test_snapshot_dataframe_particles_and_contacts(traj):
    snap = traj[3]
    p = snap.to_dataframe()
    assert len(p) == snap.n_particles
    np.testing.assert_array_equal(p[["x", "y"]].to_numpy(), snap.positions)
    np.testing.assert_array_equal(p["radius"], snap.radii)
    np.testing.assert_array_equal(p["degree"], snap.contacts.degree(snap.n_particles))
    assert p["degree"].sum() == 2 * len(snap.contacts)
    assert p.attrs["step"] == snap.step and p.attrs["pressure"] == snap.pressure
    c = snap.to_dataframe("contacts")
    assert len(c) == len(snap.contacts)
    with pytest.raises(InputError, match="'particles' or 'contacts', got 'atoms'"):
        snap.to_dataframe("atoms")


def test_trajectory_dataframe_one_row_per_frame(traj):
    df = traj.to_dataframe()
    assert len(df) == len(traj) == 7
    assert df["frame"].tolist() == list(range(7))
    s3 = traj[3]
    row = df.iloc[3]
    assert row["step"] == s3.step
    assert row["pressure"] == pytest.approx(s3.pressure, rel=1e-15)
    assert row["sigma_xy"] == s3.stress[0, 1]
    assert row["n_contacts"] == len(s3.contacts)
    assert row["z"] == pytest.approx(2 * len(s3.contacts) / s3.n_particles)
    assert row["porosity"] == s3.porosity
    # the shipped run's pressures (data/README.md)
    assert df["pressure"].round().tolist() == [10, 100, 200, 210, 300, 500, 1000]
    assert traj.to_dataframe(frames=[-1])["frame"].tolist() == [6]
    assert traj.to_dataframe(frames=slice(2, 4))["frame"].tolist() == [2, 3]


def test_result_dataframe_flattens_to_dict(eq4, traj):
    row = eq4.to_dataframe()
    assert len(row) == 1
    assert row["fit.slope"].iloc[0] == eq4.fit.slope
    assert (row["fit.ci_lo"].iloc[0], row["fit.ci_hi"].iloc[0]) == tuple(eq4.fit.ci)
    assert row["n"].iloc[0] == eq4.n
    col = growth.collapse(traj, ref_frame=2)
    states = col.to_dataframe(rows="states")
    assert len(states) == len(col.states) == 6
    with pytest.raises(InputError, match="got 'nope'"):
        col.to_dataframe(rows="nope")


def test_study_table_dataframe():
    d = json.loads((ROOT / "docs/data/studies/jam-ratio.table.json").read_text())
    table = StudyTable(d["study"], tuple(d["factors"]), tuple(d["rows"]))
    df = table.to_dataframe()
    assert len(df) == len(d["rows"])
    assert list(df.columns[:4]) == ["study", "level_index", "level", "jam_ratio"]
    y = df[df.metric == "eq6_y"].set_index("jam_ratio")["estimate"].astype(float)
    assert y.index.tolist() == [1, 2, 10, 100]
    assert y.tolist() == [r["estimate"] for r in d["rows"] if r["metric"] == "eq6_y"]
    assert "values" not in df.columns
    assert table.to_dataframe(values=True)["seeds"].iloc[0] == d["rows"][0]["seeds"]


def test_reprs_are_short_and_html_is_a_summary(traj, eq4):
    snap = traj[2]
    for obj in (snap, snap.contacts, traj, eq4):
        assert len(repr(obj)) < 400, type(obj).__name__
        html = obj._repr_html_() if hasattr(obj, "_repr_html_") else None
        if html is not None:
            assert html.startswith("<") and len(html) < 5000
    r = repr(eq4)
    assert r.startswith("<GrowthResult: Eq. 4") and eq4.verdict in r
    assert "frames" in traj._repr_html_() and "quick-hydrostatic" in traj.summary()
    assert "Eq. 4" in eq4._repr_html_()


def test_without_pandas_one_line_names_the_install(monkeypatch):
    real_import = builtins.__import__

    def no_pandas(name, *a, **kw):
        if name == "pandas" or name.startswith("pandas."):
            raise ImportError("No module named 'pandas'")
        return real_import(name, *a, **kw)

    monkeypatch.setattr(builtins, "__import__", no_pandas)
    c = ContactSet(i=[0], j=[1], fn=[1.0], branch=[[1.0, 0.0]])
    s = Snapshot.from_arrays(
        box=(4.0, 4.0), positions=[[0, 0], [1.9, 0]], radii=[1, 1], pairs=[(0, 1)], fn=[1.0]
    )
    for call in (c.to_dataframe, s.to_dataframe, StudyTable("s", (), ()).to_dataframe):
        with pytest.raises(ImportError) as e:
            call()
        msg = str(e.value)
        assert "pip install pandas" in msg and "\n" not in msg


def test_datasets_path_and_errors():
    assert datasets.names() == ("quick-hydrostatic", "quick-isobaric")
    for name in datasets.names():
        p = Path(datasets.path(name))
        assert p.is_file() and p.parent == Path(datasets.__file__).parent
        assert datasets.path(name + ".gsd") == str(p)
        # the checkout's data/ paths are links to the same files
        assert (ROOT / "data" / f"{name}.gsd").resolve() == p.resolve()
    with datasets.open_dataset("quick-isobaric") as t:
        assert len(t) == 12 and isinstance(t, forcenet.io.gsd.Trajectory)
    with pytest.raises(InputError, match="did you mean 'quick-hydrostatic'"):
        datasets.path("quick-hydrostatc")
    with pytest.raises(InputError, match="expected one of quick-hydrostatic, quick-isobaric"):
        datasets.path("paper")


def test_data_links_are_relative_symlinks():
    """git stores them as links; a relative target survives a moved checkout."""
    import os

    for name in datasets.names():
        link = ROOT / "data" / f"{name}.gsd"
        assert link.is_symlink()
        assert os.readlink(link) == f"../forcenet/datasets/{name}.gsd"
