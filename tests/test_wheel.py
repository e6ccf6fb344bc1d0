"""forcenet installs from its wheel and works outside the checkout.

The wheel is built from a copy of the package sources (``pip wheel --no-deps
--no-build-isolation``: no download, nothing written into the work tree). By default its
file list and metadata are checked (the sample trajectories inside, no tests, the
runtime extras apart from the development ones); the slow test installs it into a fresh
venv in a temporary directory and runs the README's library snippet there, from a
directory outside the checkout, with the project venv's packages as the dependencies.
"""

from __future__ import annotations

import hashlib
import os
import re
import shutil
import subprocess
import sys
import sysconfig
import zipfile
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
DATASETS = ("quick-hydrostatic", "quick-isobaric")


def _sha(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()


@pytest.fixture(scope="module")
def wheel(tmp_path_factory) -> Path:
    tmp = tmp_path_factory.mktemp("wheel")
    src = tmp / "src"
    src.mkdir()
    for name in ("pyproject.toml", "README.md", "LICENSE"):
        shutil.copy2(ROOT / name, src / name)
    ignore = shutil.ignore_patterns("__pycache__", "*.pyc", "*.nbi", "*.nbc")
    for pkg in ("forcenet", "sims"):
        shutil.copytree(ROOT / pkg, src / pkg, ignore=ignore)
    out = tmp / "dist"
    r = subprocess.run(
        [sys.executable, "-m", "pip", "wheel", "-q", "--no-deps", "--no-build-isolation",
         "--no-index", "-w", str(out), str(src)],
        capture_output=True, text=True, timeout=600,
    )  # fmt: skip
    assert r.returncode == 0, r.stderr[-3000:]
    (whl,) = out.glob("forcenet-*.whl")
    return whl


def _requires(meta: str) -> list[str]:
    return [
        line.split(":", 1)[1].strip()
        for line in meta.splitlines()
        if line.startswith("Requires-Dist:")
    ]


def test_wheel_holds_the_datasets_and_no_tests(wheel):
    with zipfile.ZipFile(wheel) as z:
        names = z.namelist()
        for d in DATASETS:
            member = f"forcenet/datasets/{d}.gsd"
            assert member in names
            # the shipped bytes, not a link or a pointer
            assert _sha(z.read(member)) == _sha((ROOT / "data" / f"{d}.gsd").read_bytes())
        meta = z.read(next(n for n in names if n.endswith(".dist-info/METADATA"))).decode()
    tops = {n.split("/")[0] for n in names}
    assert tops <= {"forcenet", "sims"} | {n for n in tops if n.endswith(".dist-info")}, tops
    assert not [n for n in names if "/tests/" in n or n.startswith("tests/")]
    assert not [n for n in names if n.endswith(".ipynb")]

    req = _requires(meta)
    core = [r for r in req if "extra ==" not in r]
    assert not [r for r in core if r.startswith("pymetis")], "pymetis is optional at run time"
    by_extra: dict[str, list[str]] = {}
    for r in req:
        m = re.search(r'extra == "([^"]+)"', r)
        if m:
            by_extra.setdefault(m.group(1), []).append(r.split(";")[0])
    assert any(r.startswith("pymetis") for r in by_extra["stiffness"])
    (all_,) = by_extra["all"]
    assert set(re.search(r"\[(.*)\]", all_).group(1).split(",")) == {
        "sims", "cluster", "network", "stiffness", "notebook",
    }  # fmt: skip
    (dev,) = by_extra["dev"]
    assert set(re.search(r"\[(.*)\]", dev).group(1).split(",")) == {"all", "test", "docs"}
    dev_tools = ("pytest", "ruff", "sphinx", "hypothesis", "nbclient")
    for extra in ("sims", "cluster", "network", "stiffness", "notebook"):
        assert not [r for r in by_extra[extra] if r.startswith(dev_tools)], extra
    assert any(r.startswith("myst-parser") for r in by_extra["docs"])
    assert {"nbclient", "nbformat", "ipykernel"} <= {
        re.split(r"[<>=\[ ]", r)[0] for r in by_extra["test"]
    }


def _readme_snippet() -> str:
    text = (ROOT / "README.md").read_text()
    start = text.index("The library in a few lines")
    m = re.search(r"```python\n(.*?)```", text[start:], re.S)
    assert m, "README.md: no python block after 'The library in a few lines'"
    return m.group(1)


def test_readme_snippet_loads_data_from_the_package():
    """The snippet must not depend on the checkout's layout (no data/ path)."""
    code = _readme_snippet()
    assert "datasets." in code
    assert "data/" not in code


@pytest.mark.slow
def test_readme_snippet_runs_from_the_installed_wheel(wheel, tmp_path):
    venv = tmp_path / "venv"
    subprocess.run([sys.executable, "-m", "venv", "--without-pip", str(venv)], check=True)
    py = venv / "bin" / "python"
    r = subprocess.run(
        [sys.executable, "-m", "pip", "--python", str(py), "install", "-q", "--no-deps",
         "--no-index", str(wheel)],
        capture_output=True, text=True, timeout=600,
    )  # fmt: skip
    assert r.returncode == 0, r.stderr[-3000:]
    work = tmp_path / "elsewhere"
    work.mkdir()
    (work / "snippet.py").write_text(
        "import forcenet, sys\nprint('FORCENET_FILE', forcenet.__file__)\n" + _readme_snippet()
    )
    # the dependencies from the project's venv; its editable forcenet is a .pth hook,
    # which PYTHONPATH entries do not run, so `import forcenet` finds the installed wheel
    env = dict(os.environ, PYTHONPATH=sysconfig.get_paths()["purelib"], MPLBACKEND="Agg")
    env.pop("PYTHONHOME", None)
    r = subprocess.run(
        [str(py), "snippet.py"], cwd=work, env=env, capture_output=True, text=True, timeout=600
    )
    assert r.returncode == 0, r.stderr[-3000:]
    where = next(line for line in r.stdout.splitlines() if line.startswith("FORCENET_FILE"))
    assert Path(where.split(" ", 1)[1]).resolve().is_relative_to(venv.resolve()), where
    assert "0.9941" in r.stdout  # the README's comment: Eq. 4 slope of the shipped run
    assert (work / "fig2.png").stat().st_size > 0


def test_citation_file_cites_this_version():
    yaml = pytest.importorskip("yaml")
    import tomllib

    cff = yaml.safe_load((ROOT / "CITATION.cff").read_text())
    for key in ("cff-version", "message", "title", "authors"):  # required by CFF 1.2.0
        assert cff.get(key), key
    project = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]
    assert str(cff["version"]) == project["version"]
    assert cff["license"] == project["license"]
    assert all(a.get("name") or a.get("family-names") for a in cff["authors"])


def test_make_installs_the_dev_extra():
    make = (ROOT / "Makefile").read_text()
    assert '-e ".[dev]"' in make and '".[all]"' not in make
