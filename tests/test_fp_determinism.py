"""Same numbers on every CPU: the simulation state path does not depend on SIMD width.

Two guards (the rule they enforce is in ``docs/architecture.md``):

1. **Dispatch levels.** The same short runs in subprocesses under numpy's default CPU
   dispatch, numpy held at AVX2 level (on a machine that has AVX-512), numpy at its
   baseline level, and numba compiling for a generic x86-64 CPU, compared bitwise.
2. **Traced operations.** A machine without AVX-512 cannot run numpy's AVX-512 loops,
   so the first guard cannot see code that rounds differently only there. The second
   runs preparation, engine steps, a continuation and the pymunk engine under
   :func:`fp_trace.trace_width_dependent` and fails on any width-dependent operation
   (transcendental ufuncs, ``**`` on float arrays, BLAS, ``einsum``, ``np.linalg``)
   that project code performs.
"""

from __future__ import annotations

import linecache
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from fp_trace import ROOT, trace_width_dependent

import forcenet
from forcenet.io import trajectory_digest

TESTS = os.path.join(ROOT, "tests") + os.sep
TINY_H = ["--preset", "quick-hydrostatic", "--n", "40", "--set", "pressures=[10,20]"]
TINY_I = ["--preset", "quick-isobaric-compressed", "--n", "40", "--set", "n_ramp=2"]


# -- guard 1: dispatch levels, compared bitwise -----------------------------------------


def _numpy_features():
    from numpy._core import _multiarray_umath as mu

    found = [f for f in mu.__cpu_dispatch__ if mu.__cpu_features__.get(f)]
    return list(mu.__cpu_dispatch__), found


def dispatch_variants() -> dict[str, dict[str, str]]:
    """The environments to compare: name -> extra environment variables."""
    dispatch, found = _numpy_features()
    out = {"numpy default dispatch": {}}
    wide = [f for f in dispatch if f.startswith(("X86_V4", "AVX512"))]
    if any(f in found for f in wide):
        out["numpy at AVX2 level"] = {"NPY_DISABLE_CPU_FEATURES": " ".join(wide)}
    if found:
        out["numpy at baseline level"] = {"NPY_DISABLE_CPU_FEATURES": " ".join(dispatch)}
    out["numba for a generic CPU"] = {"NUMBA_CPU_NAME": "generic"}
    return out


_RUN = """
import sys
from forcenet.cli import main
out = sys.argv[1]
assert main(["simulate", *{h}, "--no-progress", "--out", out + "/h.gsd"]) == 0
assert main(["simulate", *{i}, "--no-progress", "--out", out + "/i.gsd"]) == 0
assert main(["simulate", "--from", out + "/h.gsd", "--path", "isobaric:1:2",
             "--no-progress", "--out", out + "/c.gsd"]) == 0
"""


def _run_variant(tmp: Path, extra: dict[str, str]) -> dict[str, str]:
    tmp.mkdir()
    env = dict(os.environ, **extra)
    if "NUMBA_CPU_NAME" in extra:  # its own compiled code, not the shared cache
        env["NUMBA_CACHE_DIR"] = str(tmp / "numba-cache")
    code = _RUN.format(h=TINY_H, i=TINY_I)
    r = subprocess.run(
        [sys.executable, "-c", code, str(tmp)], env=env, capture_output=True, text=True, cwd=ROOT
    )
    assert r.returncode == 0, r.stderr[-2000:]
    assert "NPY_DISABLE_CPU_FEATURES" not in extra or "cannot" not in r.stderr, r.stderr
    return {name: trajectory_digest(tmp / name) for name in ("h.gsd", "i.gsd", "c.gsd")}


def test_dispatch_variants_cover_the_machine():
    v = dispatch_variants()
    _, found = _numpy_features()
    assert "numba for a generic CPU" in v
    if found:  # any x86-64 numpy wheel dispatches beyond its baseline
        assert "numpy at baseline level" in v


def test_trajectories_bitwise_equal_across_dispatch_levels(tmp_path):
    digests = {
        name: _run_variant(tmp_path / f"v{k}", extra)
        for k, (name, extra) in enumerate(dispatch_variants().items())
    }
    ref_name = "numpy default dispatch"
    for name, d in digests.items():
        assert d == digests[ref_name], f"{name} gives other bits than {ref_name}: {d}"


# -- guard 2: no width-dependent operation on the state path -----------------------------


def _state_path_runs(out: Path):
    from forcenet.cli import main

    out.mkdir(exist_ok=True)
    assert main(["simulate", *TINY_H, "--no-progress", "--out", str(out / "h.gsd")]) == 0
    assert main(["simulate", *TINY_I, "--no-progress", "--out", str(out / "i.gsd")]) == 0
    cont = ["--from", str(out / "h.gsd"), "--path", "isobaric:1:2"]
    assert main(["simulate", *cont, "--no-progress", "--out", str(out / "c.gsd")]) == 0
    pm = ["--engine", "pymunk", *TINY_H, "--no-progress"]
    assert main(["simulate", *pm, "--out", str(out / "p.gsd")]) == 0
    with forcenet.open(out / "h.gsd") as traj:  # reading back: Snapshot construction
        [s.contacts.magnitude() for s in traj]


def test_state_path_runs_no_width_dependent_operation(tmp_path, capsys):
    _state_path_runs(tmp_path / "warm")  # compile the kernels outside the trace
    with trace_width_dependent() as hits:
        _state_path_runs(tmp_path / "traced")
    capsys.readouterr()
    assert not hits, "width-dependent operations on the state path:\n" + "\n".join(
        sorted({str(h) for h in hits})
    )


# -- the tracer itself: it sees each kind of width-dependent operation -------------------


def _width_dependent_examples(x):
    a = x**3  # numpy power
    b = np.exp(x)  # transcendental ufunc
    c = x @ x  # BLAS
    d = x.dot(x)  # BLAS, method spelling
    e = np.einsum("i,i->", x, x)  # sum-of-products kernel
    f = np.linalg.norm(x)  # linalg (BLAS dot inside)
    g = (x + 1.0) ** 0.5  # power with a fractional exponent on an expression
    return a, b, c, d, e, f, g


def _exact_examples(x):
    a = x**2  # numpy's exact square
    b = x * x * x
    c = np.sqrt(x)
    d = np.sum(x * x)  # pairwise sum: fixed order
    e = 2.0**0.5  # Python floats: scalar libm, not numpy's dispatch
    k = 3
    f = k**2
    return a, b, c, d, e, f


def test_tracer_records_each_kind_of_width_dependent_operation():
    x = np.linspace(0.1, 1.0, 50)
    with trace_width_dependent(roots=(TESTS,)) as hits:
        _width_dependent_examples(x)
    ops = sorted(h.op for h in hits)
    assert any(o.startswith("'**' on numpy float, exponent 3") for o in ops), ops
    assert any(o.startswith("'**' on numpy float, exponent 0.5") for o in ops), ops
    for op in ("np.exp", "'@' on float arrays", "ndarray.dot", "np.einsum", "np.linalg.norm"):
        assert op in ops, (op, ops)
    assert all(h.where.startswith("tests/test_fp_determinism.py:") for h in hits)


def test_tracer_passes_exact_operations_and_restores_numpy():
    x = np.linspace(0.1, 1.0, 50)
    exp, einsum, norm = np.exp, np.einsum, np.linalg.norm
    with trace_width_dependent(roots=(TESTS,)) as hits:
        _exact_examples(x)
    assert hits == []
    assert (np.exp, np.einsum, np.linalg.norm) == (exp, einsum, norm)
    assert sys.gettrace() is None or "fp_trace" not in repr(sys.gettrace())


def test_tracer_flags_a_width_dependent_change_in_the_engine(tmp_path, monkeypatch, capsys):
    """Injected into the engine's mass computation, ``r**3`` (the bug this guard was
    written for) is caught on any CPU."""
    import sims.dem.engine as engine

    src = Path(engine.__file__).read_text()
    assert "m = p.density * 4.0 / 3.0 * np.pi * (r * r * r)" in src
    patched = src.replace(
        "m = p.density * 4.0 / 3.0 * np.pi * (r * r * r)",
        "m = p.density * 4.0 / 3.0 * np.pi * r**3",
    )
    code = compile(patched, engine.__file__, "exec")  # same file name: traced as project code
    lines = patched.splitlines(keepends=True)  # the source the tracer reads for that file
    monkeypatch.setitem(
        linecache.cache, engine.__file__, (len(patched), None, lines, engine.__file__)
    )
    ns = dict(engine.__dict__)
    exec(code, ns)
    monkeypatch.setattr(engine.DEMEngine, "_init_mass", ns["DEMEngine"]._init_mass)
    from forcenet.cli import main

    # numba registers numpy's ufuncs when it first compiles or loads a kernel: do that
    # before the trace replaces them
    assert main(["simulate", *TINY_H, "--no-progress", "--out", str(tmp_path / "w.gsd")]) == 0
    with trace_width_dependent() as hits:
        assert main(["simulate", *TINY_H, "--no-progress", "--out", str(tmp_path / "x.gsd")]) == 0
    capsys.readouterr()
    assert any(
        h.op == "'**' on numpy float, exponent 3" and "sims/dem/engine.py" in h.where for h in hits
    )


@pytest.mark.parametrize("name", ["quick-hydrostatic", "quick-isobaric"])
def test_shipped_data_is_what_its_command_gives(tmp_path, name):
    """data/README.md's command gives the shipped file bitwise (every frame's numbers)."""
    out = tmp_path / f"{name}.gsd"
    r = subprocess.run(
        [sys.executable, "-m", "forcenet", "simulate", "--preset", name, "--seed", "1",
         "--out", str(out), "--no-progress"],
        capture_output=True, text=True, cwd=ROOT,
    )  # fmt: skip
    assert r.returncode == 0, r.stderr[-2000:]
    assert trajectory_digest(out) == trajectory_digest(Path(ROOT) / "data" / f"{name}.gsd")
