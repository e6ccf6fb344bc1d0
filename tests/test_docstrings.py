"""numpydoc validation of forcenet's public API.

Every public function, class and method of every public module of ``forcenet`` (the
command-line modules ``forcenet.cli`` included) and of ``sims``, and the public names that
private modules of both packages export through ``__all__``, is checked with
``numpydoc.validate``:

- GL08: it has a docstring;
- PR01 / PR02: every parameter of the signature is documented, and nothing else;
- RT01: functions and methods that return something have a Returns section;
- RAISES: a function whose body raises an exception has a Raises section.

``PENDING`` lists the objects that do not pass yet, with their codes: the test fails on
any other failure, and also when a listed object passes (remove it from the list).
The list only shrinks.
"""

from __future__ import annotations

import ast
import dataclasses
import importlib
import inspect
import pkgutil
import textwrap
import warnings

import pytest

numpydoc_validate = pytest.importorskip("numpydoc.validate")
from numpydoc.docscrape import NumpyDocString  # noqa: E402

CODES = ("GL08", "PR01", "PR02", "RT01")
PACKAGES = ("forcenet", "sims")
# ``python -m forcenet`` entry point: a script, no API
SKIP_MODULES = ("forcenet.__main__",)


def _public_modules():
    for name in PACKAGES:
        pkg = importlib.import_module(name)
        yield pkg
        for info in pkgutil.walk_packages(pkg.__path__, name + "."):
            if info.name.startswith(SKIP_MODULES):
                continue
            yield importlib.import_module(info.name)


def _public_objects():
    """(dotted name, object) of every public function, class and method."""
    seen = set()
    for mod in _public_modules():
        private = any(p.startswith("_") for p in mod.__name__.split(".")[1:])
        names = getattr(mod, "__all__", None)
        if names is None:
            if private:
                continue
            names = [n for n in vars(mod) if not n.startswith("_")]
        for n in names:
            obj = getattr(mod, n, None)
            if not (inspect.isfunction(obj) or inspect.isclass(obj)):
                continue
            if getattr(obj, "__module__", None) != mod.__name__:
                continue  # documented where it is defined
            key = f"{mod.__name__}.{n}"
            if key in seen:
                continue
            seen.add(key)
            yield key, obj
            if inspect.isclass(obj):
                for mn, m in vars(obj).items():
                    if mn.startswith("_"):
                        continue
                    f = getattr(m, "__func__", m)
                    if inspect.isfunction(f) or isinstance(m, property):
                        yield f"{key}.{mn}", m


def _raises(obj) -> bool:
    f = getattr(obj, "__func__", obj)
    if isinstance(f, property):
        f = f.fget
    if not inspect.isfunction(f):
        return False
    try:
        tree = ast.parse(textwrap.dedent(inspect.getsource(f)))
    except (OSError, TypeError, SyntaxError):
        return False
    body = tree.body[0]
    nested = {
        id(n)
        for node in ast.walk(body)
        if isinstance(node, (ast.FunctionDef, ast.Lambda)) and node is not body
        for n in ast.walk(node)
    }
    return any(
        isinstance(n, ast.Raise) and n.exc is not None and id(n) not in nested
        for n in ast.walk(body)
    )


def _problems(key, obj) -> tuple[str, ...]:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        res = numpydoc_validate.validate(key)
    codes = {c for c, _ in res["errors"] if c in CODES}
    if inspect.isclass(obj) or isinstance(obj, property):
        codes.discard("RT01")
    if "PR01" in codes and dataclasses.is_dataclass(obj):
        # frozen result objects document their fields as Attributes (users read them,
        # the analyses construct them): every field must be in one of the two sections
        doc = NumpyDocString(inspect.getdoc(obj) or "")
        named = set()
        for section in ("Parameters", "Attributes"):
            for item in doc[section]:
                named |= {n.strip() for n in item.name.split(",")}
        if {f.name for f in dataclasses.fields(obj) if f.init} <= named:
            codes.discard("PR01")
    if "GL08" not in codes and _raises(obj) and "Raises\n" not in (res["docstring"] or ""):
        codes.add("RAISES")
    return tuple(sorted(codes))


OBJECTS = dict(_public_objects())

# Objects that do not pass yet (name -> codes); shrink it, never grow it.
PENDING: dict[str, tuple[str, ...]] = {}


def test_the_walk_finds_the_public_api():
    assert "forcenet.core.snapshot.Snapshot" in OBJECTS
    assert "forcenet.growth.twostate.hydrostatic_growth" in OBJECTS
    assert "forcenet.growth._common.principal_frame" in OBJECTS  # exported by __all__
    assert "forcenet.cli.main" in OBJECTS
    assert "forcenet.cli.convert.run" in OBJECTS
    assert "forcenet.cli._common.check_seed" in OBJECTS  # exported by __all__
    assert "sims.dem.engine.DEMEngine.relax" in OBJECTS
    assert "sims.protocols.stress_path" in OBJECTS
    assert "sims.presets._checkpoint.checkpoint_path" in OBJECTS  # exported by __all__
    assert len(OBJECTS) > 450


def test_validator_catches_an_undocumented_parameter(monkeypatch):
    import forcenet.core.box as box

    def bad(x, y):
        """Add.

        Parameters
        ----------
        x : float

        Returns
        -------
        float
        """
        if x < 0:
            raise ValueError("x")
        return x + y

    monkeypatch.setattr(box, "bad_example", bad, raising=False)
    bad.__module__ = "forcenet.core.box"
    assert _problems("forcenet.core.box.bad_example", bad) == ("PR01", "RAISES")


def test_public_docstrings_pass_numpydoc_validation():
    failing = {k: p for k, obj in OBJECTS.items() if (p := _problems(k, obj))}
    new = {k: p for k, p in failing.items() if k not in PENDING}
    fixed = sorted(k for k in PENDING if k in OBJECTS and k not in failing)
    gone = sorted(k for k in PENDING if k not in OBJECTS)
    msg = []
    if new:
        msg.append("docstrings failing numpydoc validation:")
        msg += [f"  {k}: {', '.join(p)}" for k, p in sorted(new.items())]
    if fixed or gone:
        msg.append("remove from PENDING (now passing or gone): " + ", ".join(fixed + gone))
    assert not msg, "\n".join(msg)
