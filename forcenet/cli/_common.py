"""Helpers shared by the commands: safe outputs and strict option values.

Every command that writes checks its outputs with :func:`check_outputs` before it
computes anything, and writes them with :func:`write_json` / :func:`save_figure`
(temporary file in the same directory, then one rename; see ``docs/safety.md``).
"""

from __future__ import annotations

import contextlib
import json
import os
import re
import sys
from pathlib import Path

import numpy as np

from forcenet._safeio import atomic_open, atomic_path, check_output, display
from forcenet.errors import InputError, WriteError

__all__ = [
    "check_frame_values",
    "check_out_dir",
    "P_TOL",
    "nearest_frame",
    "add_force",
    "check_figure_format",
    "check_outputs",
    "check_seed",
    "figure_formats",
    "plain",
    "plain_numbers",
    "save_figure",
    "write_json",
    "warn_threads",
]


def check_frame_values(file, k: int, snapshot) -> None:
    """Refuse (one line naming the file, frame and value) a frame whose numbers no
    packing has: the plausibility bounds of the importers (:func:`forcenet.io.check_snapshot`)
    on centres, radii and contact forces, checked before any analysis computes with
    them (a 1e300 N force makes sums overflow to inf or nan).

    Parameters
    ----------
    file : str or os.PathLike
        The trajectory the frame was read from (named in the message).
    k : int
        Index of the frame in ``file`` (named in the message).
    snapshot : forcenet.core.snapshot.Snapshot
        The frame: centres and radii (m), contact forces ``fn``, ``ft`` (N/m).

    Raises
    ------
    forcenet.errors.InputError
        Raised by the importers' checks when a centre, radius or contact force is
        non-finite or beyond their plausibility bounds.
    """
    from forcenet.io import check_snapshot

    check_snapshot(snapshot, f"{display(file)} frame {k}")


def add_force(parser) -> None:
    """Add the ``--force`` option (replace existing outputs) to a command's parser."""
    parser.add_argument(
        "--force", action="store_true", help="replace existing output files (atomically)"
    )


def check_outputs(args, inputs, *options: str) -> None:
    """Check every output option of ``args`` (e.g. ``"json"``, ``"plot"``) up front.

    Raises OutputIsInputError, OutputExistsError (without ``--force``) or WriteError
    before any computation; two options naming the same file are refused too, and a
    ``--plot`` whose extension matplotlib cannot write (:func:`check_figure_format`).
    """
    seen = {}
    for opt in options:
        path = getattr(args, opt, None)
        if path is None:
            continue
        flag = "--" + opt.replace("_", "-")
        real = os.path.realpath(path)
        if real in seen:
            raise InputError(f"{flag} {display(path)} is also given to {seen[real]}")
        seen[real] = flag
        if opt == "plot":  # an unknown figure format fails now, not after the computation
            check_figure_format(path, option=flag)
        check_output(path, inputs=inputs, force=getattr(args, "force", False), option=flag)


def figure_formats() -> list[str]:
    """The file extensions matplotlib can save a figure as (``png``, ``pdf``, ...)."""
    from matplotlib.backend_bases import FigureCanvasBase

    return sorted(FigureCanvasBase.get_supported_filetypes())


def check_figure_format(path, *, option: str = "--plot") -> str:
    """Refuse a figure path whose extension matplotlib cannot write; return the format.

    The format follows the extension of ``path`` (the user's name, not a temporary
    file's); a missing or unknown extension is one line naming the path and the
    accepted extensions.
    """
    ext = os.path.splitext(os.fspath(path))[1].lstrip(".").lower()
    formats = figure_formats()
    if ext not in formats:
        what = f"extension .{ext} is not a figure format" if ext else "has no file extension"
        raise InputError(
            f"{option} {display(path)}: {what}; expected one of "
            + ", ".join("." + f for f in formats)
        )
    return ext


#: Largest number of seeds one --seeds value may give (sims.ensemble.MAX_MEMBERS).
MAX_SEEDS = 10_000


def parse_seeds(text: str, option: str = "--seeds") -> list[int]:
    """``"1-4"`` or ``"1,2,5"`` (or both: ``"1-3,7"``) -> list of ints, validated and bounded
    (errors name ``option``)."""
    out: list[int] = []
    want = "like '1-4' or '1,2,5' (seeds >= 0)"
    for k, part in enumerate(text.split(","), 1):
        part = part.strip()
        if not part:
            raise InputError(f"{option} {text!r}: item {k} is empty; expected seeds {want}")
        try:
            a, b = (int(x) for x in part.split("-")) if "-" in part else (int(part),) * 2
        except ValueError:
            raise InputError(
                f"{option} {text!r}: item {part!r} is not a seed; expected {want}"
            ) from None
        if b < a:
            raise InputError(f"{option} {text!r}: range {part!r} runs backwards")
        if b - a + 1 + len(out) > MAX_SEEDS:
            raise InputError(
                f"{option} {text!r} gives {b - a + 1 + len(out)} seeds; at most "
                f"{MAX_SEEDS} are allowed"
            )
        out += list(range(a, b + 1))
        if len(out) > MAX_SEEDS:
            raise InputError(f"{option} {text!r} gives more than {MAX_SEEDS} seeds")
    if len(set(out)) != len(out):
        dup = sorted({s for s in out if out.count(s) > 1})
        raise InputError(f"{option} {text!r} repeats seed(s) {dup}")
    return out


def check_seed(value, option: str = "--seed") -> int:
    """Refuse a seed that is not an integer >= 0 (numpy's generators need one)."""
    if isinstance(value, bool) or not isinstance(value, int) or value < 0:
        raise InputError(f"{option} must be an integer >= 0, got {value!r}")
    return value


def plain(x) -> str:
    """A number as plain text (``nan``, ``1.5``), never ``np.float64(1.5)``."""
    if isinstance(x, str):
        return x
    try:
        return f"{float(x):g}"
    except (TypeError, ValueError):
        return str(x)


def write_json(path, obj, **dumps) -> None:
    """Serialise ``obj`` first, then write it atomically (no truncated JSON, ever)."""
    text = json.dumps(obj, **dumps)
    with atomic_open(path) as fh:
        fh.write(text)


def save_figure(fig_or_ax, path) -> None:
    """Save a figure atomically (temporary file with the same extension, then rename)."""
    from forcenet import plot

    with atomic_path(path) as tmp:
        plot.save(fig_or_ax, tmp)


def warn_threads(threads) -> str | None:
    """Print (and return) a warning when more threads are asked for than there are cores."""
    cores = os.cpu_count() or 1
    if threads is None or threads <= cores:
        return None
    msg = (
        f"--threads {threads} exceeds the {cores} core(s) of this machine; the run "
        "will be slower, not faster (oversubscription)"
    )
    print(f"forcenet: warning: {msg}", file=sys.stderr)
    return msg


_NUMPY_REPR = re.compile(r"np\.(?:float|int|uint|bool)_?\d*\(([^()]*)\)")


@contextlib.contextmanager
def plain_numbers():
    """Re-raise forcenet errors with numpy reprs (``np.float64(8.99)``) as plain numbers."""
    from forcenet.errors import ForcenetError

    try:
        yield
    except ForcenetError as exc:
        msg = str(exc)
        if "np." not in msg:
            raise
        try:
            new = type(exc)(_NUMPY_REPR.sub(r"\1", msg))
        except TypeError:  # an error class with another signature: keep it as is
            raise exc from None
        raise new from None


# a pressure given for a frame must be within this fraction of the frame's
P_TOL = 0.05


def nearest_frame(pressures: np.ndarray, target: float, what: str, tol: float = P_TOL) -> int:
    """Index of the frame whose pressure is within ``tol`` of ``target`` (refused, not
    snapped, when none is: the message names ``what`` and the frames' range)."""
    if not (np.isfinite(target) and target > 0):
        raise InputError(f"{what} must be a finite pressure > 0 N/m, got {target!r}")
    k = int(np.argmin(np.abs(pressures - target)))
    lo, hi = float(np.min(pressures)), float(np.max(pressures))
    if abs(pressures[k] - target) > tol * abs(target):
        where = (
            "outside the trajectory's range"
            if not lo * (1 - tol) <= target <= hi * (1 + tol)
            else "not near any frame"
        )
        raise InputError(
            f"{what} {target:g} N/m is {where} (frames span {lo:.6g}..{hi:.6g} N/m; the "
            f"nearest, frame {k}, has p = {pressures[k]:.6g} N/m, more than {tol:.0%} away)"
        )
    return k


def check_out_dir(path, *, inputs=(), option: str = "--out") -> Path:
    """Refuse an output directory that cannot be written, before anything runs.

    One line naming ``option`` and the problem: an existing file where a directory is
    expected, a missing parent, a read-only directory or file system, an input.
    """
    try:
        return Path(check_output(path, inputs=inputs, kind="dir", option=option))
    except WriteError as exc:  # "<dir>: write failed: <reason>" -> name the option too
        msg = str(exc).splitlines()[0]
        raise WriteError(f"{option} {msg}" if not msg.startswith(option) else msg) from None
