"""The package layout keeps its import rules (docs/architecture.md).

Walks the ASTs of every module of ``forcenet/`` and ``sims/`` (imports inside functions
included) and fails on

- an import cycle among the project's modules;
- a module-level import of ``sims`` from ``forcenet`` outside ``forcenet/cli`` (the
  workflows may import ``sims`` inside functions only; the analyses never);
- a private name (``_name``) imported from another module, unless that module's own
  name starts with ``_`` (a module of shared helpers: ``_validate``, ``_common``,
  ``_format``, ...).
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("forcenet", "sims")


def _modules() -> dict[str, Path]:
    mods = {}
    for pkg in PACKAGES:
        for f in sorted((ROOT / pkg).rglob("*.py")):
            parts = list(f.relative_to(ROOT).with_suffix("").parts)
            if parts[-1] == "__init__":
                parts = parts[:-1]
            mods[".".join(parts)] = f
    return mods


MODULES = _modules()


def _imports(name: str, path: Path):
    """(target module, imported names, lineno, at module level?) of every import."""
    tree = ast.parse(path.read_text(), filename=str(path))
    base = name.split(".") if path.name == "__init__.py" else name.split(".")[:-1]
    toplevel = {id(n) for n in tree.body}
    # imports directly under module-level if/try blocks count as module level too
    for node in tree.body:
        if isinstance(node, (ast.If, ast.Try)):
            toplevel |= {
                id(n) for n in ast.walk(node) if isinstance(n, (ast.Import, ast.ImportFrom))
            }
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            for a in node.names:
                yield a.name, (), node.lineno, id(node) in toplevel
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                mod = ".".join(
                    base[: len(base) - (node.level - 1)] + ([node.module] if node.module else [])
                )
            else:
                mod = node.module or ""
            yield mod, tuple(a.name for a in node.names), node.lineno, id(node) in toplevel


def _resolve(target: str) -> str | None:
    while target and target not in MODULES:
        target = target.rpartition(".")[0]
    return target or None


def _graph() -> dict[str, set[str]]:
    """Module -> modules it imports. ``from pkg import name`` depends on ``pkg.name``
    when that is a module, else on ``pkg`` itself (its ``__init__``)."""
    edges: dict[str, set[str]] = {m: set() for m in MODULES}
    for m, f in MODULES.items():
        for mod, names, _, _ in _imports(m, f):
            if names:
                targets = [f"{mod}.{n}" if f"{mod}.{n}" in MODULES else mod for n in names]
            else:
                targets = [mod]
            for t in targets:
                r = _resolve(t)
                if r is not None and r != m:
                    edges[m].add(r)
    return edges


def _cycles(edges: dict[str, set[str]]) -> list[list[str]]:
    """Strongly connected components with more than one module (Tarjan, iterative)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on: set[str] = set()
    out: list[list[str]] = []
    counter = 0
    for root in edges:
        if root in index:
            continue
        work = [(root, iter(sorted(edges[root])))]
        index[root] = low[root] = counter
        counter += 1
        stack.append(root)
        on.add(root)
        while work:
            v, it = work[-1]
            w = next(it, None)
            if w is not None:
                if w not in index:
                    index[w] = low[w] = counter
                    counter += 1
                    stack.append(w)
                    on.add(w)
                    work.append((w, iter(sorted(edges[w]))))
                elif w in on:
                    low[v] = min(low[v], index[w])
                continue
            work.pop()
            if work:
                low[work[-1][0]] = min(low[work[-1][0]], low[v])
            if low[v] == index[v]:
                comp = []
                while True:
                    w = stack.pop()
                    on.discard(w)
                    comp.append(w)
                    if w == v:
                        break
                if len(comp) > 1:
                    out.append(sorted(comp))
    return out


def test_the_walker_sees_the_package():
    assert "forcenet.core.snapshot" in MODULES and "sims.presets" in MODULES
    edges = _graph()
    assert "forcenet.core.box" in edges["forcenet.core.snapshot"]


def test_cycle_finder_finds_a_planted_cycle():
    edges = {"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}
    assert _cycles(edges) == [["a", "b", "c"]]
    assert _cycles({"a": {"b"}, "b": set()}) == []


def test_no_import_cycles():
    cycles = _cycles(_graph())
    assert not cycles, "import cycles: " + "; ".join(" <-> ".join(c) for c in cycles)


def test_forcenet_imports_sims_only_inside_functions_or_in_the_cli():
    bad = []
    for m, f in MODULES.items():
        if not m.startswith("forcenet") or m.startswith("forcenet.cli"):
            continue
        for mod, _, line, toplevel in _imports(m, f):
            if (mod == "sims" or mod.startswith("sims.")) and toplevel:
                bad.append(f"{f.relative_to(ROOT)}:{line}: imports {mod} at module level")
    assert not bad, "\n".join(bad)


def test_analyses_never_import_sims():
    bad = []
    for m, f in MODULES.items():
        if not m.startswith("forcenet") or m.startswith(("forcenet.cli", "forcenet.workflows")):
            continue
        for mod, _, line, _ in _imports(m, f):
            if mod == "sims" or mod.startswith("sims."):
                bad.append(f"{f.relative_to(ROOT)}:{line}: imports {mod}")
    assert not bad, "\n".join(bad)


@pytest.mark.parametrize("pkg", PACKAGES)
def test_no_private_names_across_modules(pkg):
    bad = []
    for m, f in MODULES.items():
        if not m.startswith(pkg):
            continue
        for mod, names, line, _ in _imports(m, f):
            if not mod.startswith(PACKAGES):
                continue
            if mod.rpartition(".")[2].startswith("_"):
                continue  # a module of shared helpers
            for n in names:
                if not n.startswith("_") or n.startswith("__"):
                    continue
                if f"{mod}.{n}" in MODULES and n.startswith("_"):
                    continue  # a shared-helper module itself (from forcenet import _validate)
                bad.append(f"{f.relative_to(ROOT)}:{line}: from {mod} import {n}")
    assert not bad, "private names imported across modules:\n" + "\n".join(bad)


# -- what crosses a package boundary is public ---------------------------------------------
# A "package" here is a sub-package of forcenet or sims (forcenet.report, sims.presets, ...).
# Private modules and names (a leading underscore) serve their own package only. The
# top-level private modules of forcenet (forcenet._safeio, _progress, _json, _results,
# _tables, _validate, _deprecate, _version) are forcenet's shared internals: any forcenet
# module may use them, nothing outside forcenet (sims uses forcenet.safeio and
# forcenet.progress). Benchmarks and examples use public names only; the two that
# measure private machinery itself are named here with their reason.
WHITE_BOX = {
    "benchmarks/bench_stiffness_factor.py": "times forcenet.stiffness.solve's private "
    "factorisation against cvxopt and SuiteSparse",
    "benchmarks/profile_engine_step.py": "profiles the private numba kernels one by one",
    "examples/calibrate_growth_intervals.py": "drives the private calibration helpers of "
    "forcenet.growth._calibration that the tests share, to write docs/data/calibration",
}


def _package(module: str) -> str:
    parts = module.split(".")
    return ".".join(parts[:2]) if len(parts) > 1 else parts[0]


def _private_crossings(importer: str, path: Path):
    """(line, text) of every import by ``importer`` of a private module or name that
    belongs to another package."""
    inside = importer.split(".")[0] in PACKAGES
    for mod, names, line, _ in _imports(importer, path):
        if not mod.startswith(PACKAGES):
            continue
        for name in names or (None,):
            full = mod if name is None else f"{mod}.{name}"
            parts = full.split(".")
            private = [p for p in parts[1:] if p.startswith("_") and not p.startswith("__")]
            if not private:
                continue
            if inside and _package(importer) == _package(mod) and "." in mod:
                continue  # a package's own private pieces
            shared = parts[0] == "forcenet" and len(parts) > 1 and parts[1].startswith("_")
            if importer.startswith("forcenet") and shared and private == [parts[1]]:
                continue  # forcenet's shared internals, from inside forcenet
            yield line, f"from {mod} import {name}" if name else f"import {mod}"


def _scripts():
    for d in ("benchmarks", "examples"):
        for f in sorted((ROOT / d).rglob("*.py")):
            rel = f.relative_to(ROOT).as_posix()
            if rel not in WHITE_BOX:
                yield rel.removesuffix(".py").replace("/", "."), f


def test_no_private_imports_across_packages():
    bad = []
    for m, f in list(MODULES.items()) + list(_scripts()):
        for line, text in _private_crossings(m, f):
            bad.append(f"{f.relative_to(ROOT)}:{line}: {text}")
    assert not bad, "private modules or names used across packages:\n" + "\n".join(bad)


def test_the_crossing_check_sees_a_planted_import(tmp_path):
    f = tmp_path / "bench_x.py"
    f.write_text(
        "from forcenet.report._format import fmt\n"
        "from forcenet.stiffness.solve import _Factor\n"
        "from forcenet._safeio import atomic_open\n"
        "from forcenet.report import fmt\n"
    )
    found = [t for _, t in _private_crossings("benchmarks.bench_x", f)]
    assert found == [
        "from forcenet.report._format import fmt",
        "from forcenet.stiffness.solve import _Factor",
        "from forcenet._safeio import atomic_open",
    ]
    inside = tmp_path / "mod.py"
    inside.write_text(
        "from forcenet.report._format import fmt\nfrom forcenet._safeio import atomic_open\n"
    )
    assert [t for _, t in _private_crossings("forcenet.workflows.x", inside)] == [
        "from forcenet.report._format import fmt"
    ]
    assert list(_private_crossings("forcenet.report.x", inside)) == []
    assert [t for _, t in _private_crossings("sims.x", inside)] == [
        "from forcenet.report._format import fmt",
        "from forcenet._safeio import atomic_open",
    ]


# -- every package re-exports the public names of its modules -------------------------------
NAMESPACES = {
    "forcenet.core.vec2": "a namespace of short 2D names (vec2.norm), ambiguous in forcenet.core",
    "forcenet.cli": "the command line, not a library",
}


def _reexport_gaps():
    import importlib
    import pkgutil

    import forcenet

    gaps = {}
    for info in pkgutil.walk_packages(forcenet.__path__, "forcenet."):
        name = info.name
        if not info.ispkg or any(p.startswith("_") for p in name.split(".")[1:]):
            continue
        if name in NAMESPACES or name == "forcenet.workflows":
            continue  # workflows: its functions carry the names of their modules
        pkg = importlib.import_module(name)
        exported = set(getattr(pkg, "__all__", ()))
        for sub in pkgutil.iter_modules(pkg.__path__, name + "."):
            if sub.name.rpartition(".")[2].startswith("_") or sub.name in NAMESPACES:
                continue
            mod = importlib.import_module(sub.name)
            missing = [n for n in getattr(mod, "__all__", ()) if n not in exported]
            if missing:
                gaps[sub.name] = missing
    return gaps


def test_packages_reexport_their_modules_public_names():
    gaps = _reexport_gaps()
    assert not gaps, f"public names missing from their package's __init__: {gaps}"


def test_tests_are_named_after_behaviour_not_issue_items():
    bad = []
    for f in sorted((ROOT / "tests").glob("test_*.py")):
        for k, line in enumerate(f.read_text().splitlines(), 1):
            s = line.lstrip()
            if s.startswith("def test_item") or s.startswith("def test_issue"):
                bad.append(f"{f.name}:{k}: {s.split('(')[0]}")
    assert not bad, "\n".join(bad)
