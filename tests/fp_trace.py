"""Trace the floating-point numpy operations that project code runs.

The simulation state path (``sims``, and the ``forcenet.core`` / ``forcenet.io`` code it
calls) must give the same bits on every x86-64 CPU. numpy picks its loops at import
time by CPU (baseline, AVX2, AVX-512), and some of those loops round differently:
transcendental ufuncs (``power``, ``exp``, ``log``, ``tanh``, ...), and everything that
goes to BLAS or to SIMD sum-of-products kernels (``dot``, ``matmul``/``@``, ``einsum``,
``np.linalg``). The rule is written in ``docs/architecture.md``.

:func:`trace_width_dependent` records every such operation that project code performs
while the block runs, whatever CPU the test runs on, so a machine without AVX-512 still
catches code that would round differently on one. Three mechanisms together:

- the width-dependent functions of the ``numpy`` and ``numpy.linalg`` namespaces are
  replaced by recording wrappers (a call made directly or through a library that calls
  them through the namespace, e.g. scipy, is attributed to the innermost project frame);
- an opcode tracer on project frames sees every ``**`` and ``@`` that runs and checks
  its operands: a numpy float operand is recorded, except ``x ** 2`` (numpy's exact
  square); an operand that cannot be re-evaluated without side effects is recorded as
  unknown, so the code must say it plainly;
- a profile hook sees ``ndarray.dot`` method calls.

Python's own float arithmetic (``math.*``, ``float ** float``) is scalar libm and does
not depend on numpy's dispatch; it is not recorded. Numba kernels are compiled code and
are not traced: the dispatch-level guard in ``tests/test_fp_determinism.py`` covers them.
"""

from __future__ import annotations

import ast
import contextlib
import dis
import functools
import linecache
import os
import sys
from dataclasses import dataclass

import numpy as np

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
PROJECT_DIRS = tuple(os.path.join(ROOT, d) + os.sep for d in ("sims", "forcenet"))

#: ufuncs whose float loops are CPU-dispatched approximations (SVML / SIMD polynomials)
WIDTH_DEPENDENT_UFUNCS = (
    "exp",
    "exp2",
    "expm1",
    "log",
    "log2",
    "log10",
    "log1p",
    "power",
    "float_power",
    "cbrt",
    "sin",
    "cos",
    "tan",
    "arcsin",
    "arccos",
    "arctan",
    "arctan2",
    "sinh",
    "cosh",
    "tanh",
    "arcsinh",
    "arccosh",
    "arctanh",
    "hypot",
    "logaddexp",
    "logaddexp2",
)
#: functions that go to BLAS or to SIMD sum-of-products kernels
WIDTH_DEPENDENT_FUNCS = (
    "dot",
    "vdot",
    "inner",
    "matmul",
    "einsum",
    "tensordot",
    "cov",
    "corrcoef",
    "convolve",
    "correlate",
    "polyfit",
    "vecdot",
)


@dataclass(frozen=True)
class Hit:
    """One width-dependent operation run by project code."""

    op: str
    where: str  # "path/relative/to/repo.py:line"

    def __str__(self) -> str:
        return f"{self.where}: {self.op}"


def _is_float(x) -> bool:
    if isinstance(x, np.ndarray):
        return x.dtype.kind in "fc"
    if isinstance(x, (np.floating, np.complexfloating)):
        return True
    if isinstance(x, (list, tuple)):
        return any(_is_float(v) for v in x)
    return isinstance(x, float)


_SELF = os.path.abspath(__file__)


def _traced(filename, roots) -> bool:
    return filename.startswith(roots) and filename != _SELF


def _project_frame(frame, roots):
    while frame is not None:
        if _traced(frame.f_code.co_filename, roots):
            return frame
        frame = frame.f_back
    return None


def _where(frame) -> str:
    return f"{os.path.relpath(frame.f_code.co_filename, ROOT)}:{frame.f_lineno}"


class _Recorder:
    def __init__(self, roots):
        self.roots = roots
        self.hits: list[Hit] = []
        self._ops_cache: dict = {}
        self._ast_cache: dict = {}
        self._busy = False

    # -- namespace wrappers ------------------------------------------------------------
    def wrap(self, name, fn):
        rec = self

        @functools.wraps(fn)
        def wrapper(*args, **kw):
            if not rec._busy and any(_is_float(a) for a in (*args, *kw.values())):
                fr = _project_frame(sys._getframe(1), rec.roots)
                if fr is not None:
                    rec.hits.append(Hit(f"np.{name}", _where(fr)))
            return fn(*args, **kw)

        return wrapper

    # -- opcode tracing of ** and @ ----------------------------------------------------
    def _binops(self, code):
        ops = self._ops_cache.get(code)
        if ops is None:
            ops = {}
            positions = list(code.co_positions())
            for ins in dis.get_instructions(code):
                if ins.opname == "BINARY_OP" and ins.argrepr in ("**", "**=", "@", "@="):
                    ops[ins.offset] = (ins.argrepr, positions[ins.offset // 2])
            self._ops_cache[code] = ops
        return ops

    def _node(self, filename, pos):
        tree = self._ast_cache.get(filename)
        if tree is None:
            tree = ast.parse("".join(linecache.getlines(filename)))
            self._ast_cache[filename] = tree
        lineno, end_lineno, col, end_col = pos
        for node in ast.walk(tree):
            if (
                isinstance(node, (ast.BinOp, ast.AugAssign))
                and getattr(node, "lineno", None) == lineno
                and node.end_lineno == end_lineno
                and node.col_offset == col
                and node.end_col_offset == end_col
            ):
                return node
        return None

    def _value(self, node, frame):
        """The operand's value, or ``None`` when it cannot be evaluated safely."""
        unsafe = (ast.Call, ast.Await, ast.Yield, ast.YieldFrom, ast.NamedExpr, ast.Lambda)
        if any(isinstance(n, unsafe) for n in ast.walk(node)):
            return None
        try:
            self._busy = True
            return (
                eval(
                    compile(ast.Expression(node), "<fp_trace>", "eval"),
                    frame.f_globals,
                    frame.f_locals,
                ),
            )
        except Exception:
            return None
        finally:
            self._busy = False

    def local_trace(self, frame, event, arg):
        if event != "opcode":
            return self.local_trace
        ops = self._binops(frame.f_code)
        hit = ops.get(frame.f_lasti)
        if hit is None:
            return self.local_trace
        sym, pos = hit
        node = self._node(frame.f_code.co_filename, pos)
        if node is None:
            self.hits.append(Hit(f"'{sym}' (operands unknown)", _where(frame)))
            return self.local_trace
        left, right = (
            (node.target, node.value)
            if isinstance(node, ast.AugAssign)
            else (node.left, node.right)
        )
        lv, rv = self._value(left, frame), self._value(right, frame)
        if lv is None or rv is None:
            self.hits.append(Hit(f"'{sym}' (operands not evaluable)", _where(frame)))
            return self.local_trace
        a, b = lv[0], rv[0]
        if sym.startswith("**"):
            exact_square = isinstance(b, (int, float)) and not isinstance(b, bool) and b == 2
            if (
                (_is_float(a) or _is_float(b))
                and isinstance(a, (np.ndarray, np.generic))
                and not exact_square
            ):
                self.hits.append(Hit(f"'**' on numpy float, exponent {b!r}", _where(frame)))
        elif (
            isinstance(a, np.ndarray) and _is_float(a) or isinstance(b, np.ndarray) and _is_float(b)
        ):
            self.hits.append(Hit("'@' on float arrays", _where(frame)))
        return self.local_trace

    def global_trace(self, frame, event, arg):
        if event == "call" and _traced(frame.f_code.co_filename, self.roots):
            if self._binops(frame.f_code):
                frame.f_trace_opcodes = True
                return self.local_trace
        return None

    # -- ndarray.dot -------------------------------------------------------------------
    def profile(self, frame, event, arg):
        if event == "c_call" and getattr(arg, "__name__", "") == "dot":
            if isinstance(getattr(arg, "__self__", None), np.ndarray):
                fr = _project_frame(frame, self.roots)
                if fr is not None and _is_float(arg.__self__):
                    self.hits.append(Hit("ndarray.dot", _where(fr)))


@contextlib.contextmanager
def trace_width_dependent(roots=PROJECT_DIRS):
    """Record the width-dependent float operations project code runs in the block.

    Parameters
    ----------
    roots : tuple of str
        Directory prefixes (with a trailing separator) of the code whose operations
        are recorded; default ``sims/`` and ``forcenet/``.

    Yields the list of :class:`Hit` (filled as the block runs). Not thread-safe: run the
    traced code single-threaded. Compile (or load) the numba kernels before the block:
    numba reads numpy's ufuncs from the namespace when it first compiles.
    """
    rec = _Recorder(tuple(roots))
    saved = []
    for mod, names in (
        (np, WIDTH_DEPENDENT_UFUNCS + WIDTH_DEPENDENT_FUNCS),
        (np.linalg, tuple(n for n in np.linalg.__all__ if callable(getattr(np.linalg, n)))),
    ):
        prefix = "linalg." if mod is np.linalg else ""
        for name in names:
            fn = getattr(mod, name, None)
            if fn is None or isinstance(fn, type):
                continue
            saved.append((mod, name, fn))
            setattr(mod, name, rec.wrap(prefix + name, fn))
    old_trace, old_profile = sys.gettrace(), sys.getprofile()
    sys.settrace(rec.global_trace)
    sys.setprofile(rec.profile)
    try:
        yield rec.hits
    finally:
        sys.settrace(old_trace)
        sys.setprofile(old_profile)
        for mod, name, fn in saved:
            setattr(mod, name, fn)
