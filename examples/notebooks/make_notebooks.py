"""Write the example notebooks of this folder (valid nbformat 4, stored without outputs).

    .venv/bin/python examples/notebooks/make_notebooks.py

The notebooks are generated from the cells below so that they stay valid and small;
``tests/test_notebooks.py`` executes each one (nbclient) and checks that the stored
files are what this script writes. Edit the cells here, then re-run the script.
"""

from __future__ import annotations

import sys
from pathlib import Path

import nbformat
from nbformat.v4 import new_code_cell, new_markdown_cell, new_notebook

HERE = Path(__file__).resolve().parent

# the checkout's root, for files that are not shipped in the package (study tables,
# other codes' reference output); the sample trajectories come from forcenet.datasets
FIND_ROOT = (
    'ROOT = next(p for p in [Path.cwd(), *Path.cwd().parents] if (p / "pyproject.toml").exists())'
)

NOTEBOOKS = {
    "01_trajectory_graph_eq4.ipynb": [
        new_markdown_cell(
            "# A trajectory, its contact network and Eq. 4\n\n"
            "Load a shipped trajectory, look at its states as a table, turn one state into "
            "a weighted graph, and test the paper's Eq. 4 (df/f = dp/p) on the "
            "p = 200 -> 210 N/m increment (the paper's Fig. 2)."
        ),
        new_code_cell(
            "%matplotlib inline\n"
            "from forcenet import datasets, growth, network, plot\n\n"
            'traj = datasets.open_dataset("quick-hydrostatic")\n'
            "traj"
        ),
        new_markdown_cell("One row per frame: stress (N/m), porosity, contacts, coordination."),
        new_code_cell(
            "states = traj.to_dataframe()\n"
            'states[["frame", "stage", "pressure", "porosity", "n_contacts", "z"]]'
        ),
        new_code_cell(
            "ref, cur = traj[2], traj[3]\n"
            'contacts = ref.to_dataframe("contacts")  # one row per contact, _x/_y columns\n'
            'contacts[["i", "j", "fn", "ft", "f", "normal_x", "normal_y"]].describe()'
        ),
        new_markdown_cell("The contact network as a networkx graph, weighted by |f| (N)."),
        new_code_cell(
            "g = network.to_networkx(ref)\n"
            "degrees = [d for _, d in g.degree()]\n"
            'print(g.number_of_nodes(), "particles,", g.number_of_edges(), "contacts")\n'
            'print("mean degree", sum(degrees) / len(degrees))\n'
            "assert g.number_of_edges() == len(ref.contacts)"
        ),
        new_markdown_cell("Eq. 4: the slope of df against f dp/p over the persisting contacts."),
        new_code_cell(
            "eq4 = growth.hydrostatic_growth(ref, cur)\n"
            "print(eq4.summary())\n"
            "row = eq4.to_dataframe()\n"
            'row[["p_ref", "p_cur", "n", "fit.slope", "fit.ci_lo", "fit.ci_hi", "fit.r2"]]'
        ),
        new_code_cell("ax = plot.growth_scatter(eq4)"),
        new_code_cell("traj.close()"),
    ],
    "02_study_table.ipynb": [
        new_markdown_cell(
            "# A parameter study as a table\n\n"
            "The jam-ratio study (`examples/studies/jam-ratio.toml`): the isobaric "
            "preparation jammed at 1, 2, 10 and 100 times below the test pressure, 4 seeds "
            "per level, every test pooled over the seeds. The table is the shipped "
            "`docs/data/studies/jam-ratio.table.json` (`forcenet study report`)."
        ),
        new_code_cell(
            "%matplotlib inline\n"
            "import json\n"
            "from pathlib import Path\n\n"
            "import matplotlib.pyplot as plt\n\n"
            "from forcenet.workflows.study import StudyTable\n\n" + FIND_ROOT + "\n\n"
            'd = json.loads((ROOT / "docs/data/studies/jam-ratio.table.json").read_text())\n'
            'table = StudyTable(d["study"], tuple(d["factors"]), tuple(d["rows"]))\n'
            "df = table.to_dataframe()\n"
            "df.head()"
        ),
        new_markdown_cell("The Eq. 6 slopes per level, with their pooled 95% intervals."),
        new_code_cell(
            'eq6 = df[df.metric.isin(["eq6_x", "eq6_y"])]\n'
            'wide = eq6.pivot(index="jam_ratio", columns="metric", values="estimate")\n'
            "assert list(wide.index) == [1, 2, 10, 100]\n"
            "wide"
        ),
        new_code_cell(
            "fig, ax = plt.subplots(figsize=(4.5, 3.2))\n"
            'for metric, rows in eq6.groupby("metric"):\n'
            "    est = rows.estimate.astype(float)\n"
            "    err = [est - rows.ci_lo, rows.ci_hi - est]\n"
            '    ax.errorbar(rows.jam_ratio, est, yerr=err, marker="o", capsize=3, label=metric)\n'
            'ax.axhline(1.0, color="k", lw=0.8, ls="--", label="Eq. 6 prediction")\n'
            'ax.set_xscale("log")\n'
            'ax.set_xlabel("test pressure / jamming pressure")\n'
            'ax.set_ylabel("Eq. 6 slope (pooled, 95% CI)")\n'
            "ax.legend(frameon=False)"
        ),
        new_markdown_cell("Rows whose interval excludes the prediction, after the BH correction."),
        new_code_cell(
            'df[(df.q_value < 0.05)][["level", "metric", "estimate", "prediction", "q_value"]]'
        ),
    ],
    "03_import_yade.ipynb": [
        new_markdown_cell(
            "# A packing from another code: YADE\n\n"
            "Two states of a 300-disc YADE run (the hydrostatic increment p = 1000 -> 1010 "
            "N/m, `VTKExporter` files under `tests/reference/yade/hydrostatic/` in the "
            "source tree) read as Snapshots, then the same Eq. 4 test as on forcenet's own "
            "runs. Other importers: `forcenet.io.read_lammps_dump`, `read_pegs`, "
            "`read_csv` (docs/importers.md)."
        ),
        new_code_cell(
            "%matplotlib inline\n"
            "from pathlib import Path\n\n"
            "from forcenet import growth, plot\n"
            "from forcenet.io.yade import read_yade\n\n" + FIND_ROOT + "\n\n"
            'REF = ROOT / "tests/reference/yade/hydrostatic"\n\n\n'
            "def state(name):\n"
            "    return read_yade(\n"
            '        REF / f"{name}-spheres-00000000.vtk",\n'
            '        REF / f"{name}-intrs-00000000.vtk",\n'
            '        REF / f"{name}-periCell-00000001.vtk",\n'
            "        friction=0.5,\n"
            '        params={"E": 1e9, "kt_ratio": 1.0, "mu": 0.5},\n'
            "    )\n\n\n"
            'start, end = state("start"), state("end")\n'
            "start"
        ),
        new_code_cell(
            "particles = start.to_dataframe()  # one row per disc\n"
            'particles[["radius", "degree", "strength"]].describe()'
        ),
        new_code_cell(
            "eq4 = growth.hydrostatic_growth(start, end)\n"
            "print(eq4.summary())\n"
            "assert 0.5 < eq4.fit.slope < 1.5"
        ),
        new_code_cell("ax = plot.growth_scatter(eq4)"),
    ],
}


def build(name: str):
    """The notebook ``name`` as an nbformat object (no outputs)."""
    nb = new_notebook(cells=NOTEBOOKS[name])
    nb.metadata["kernelspec"] = {
        "display_name": "Python 3",
        "language": "python",
        "name": "python3",
    }
    nb.metadata["language_info"] = {"name": "python"}
    for k, cell in enumerate(nb.cells):
        cell["id"] = f"cell-{k}"  # stable ids: the stored files do not change between runs
    nbformat.validate(nb)
    return nb


def text(name: str) -> str:
    """The file content of notebook ``name``."""
    return nbformat.writes(build(name)) + "\n"


def main(argv=None) -> int:
    for name in NOTEBOOKS:
        path = HERE / name
        tmp = path.with_name(f".{name}.tmp")
        tmp.write_text(text(name))
        tmp.replace(path)
        print(path)
    return 0


if __name__ == "__main__":
    sys.exit(main())
