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
    "frame_index",
    "check_out_dir",
    "check_preset",
    "P_TOL",
    "nearest_frame",
    "add_force",
    "add_json",
    "add_which",
    "add_progress",
    "deprecated",
    "did_you_mean",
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


def frame_index(k: int, n: int, file=None, option: str = "--frame") -> int:
    """``k`` (negative from the end) as an index into ``n`` frames, or one InputError line.

    Parameters
    ----------
    k : int
        The frame the user asked for.
    n : int
        Frames in the trajectory.
    file : str or os.PathLike, optional
        Named in the message when given.
    option : str, default "--frame"
        The option that gave ``k`` (named in the message).

    Returns
    -------
    int
        ``k % n``.

    Raises
    ------
    forcenet.errors.InputError
        When ``k`` is outside ``[-n, n)``.
    """
    if not -n <= k < n:
        where = "" if file is None else f" of {file}"
        raise InputError(f"{option} {k} out of range for {n} frame(s){where}")
    return k % n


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
    """Add the ``--force`` option (replace existing outputs) to a command's parser.

    Parameters
    ----------
    parser : argparse.ArgumentParser
        The command's parser; gains ``--force`` (``store_true``).
    """
    parser.add_argument(
        "--force", action="store_true", help="replace existing output files (atomically)"
    )


def check_outputs(args, inputs, *options: str) -> None:
    """Check every output option of ``args`` (e.g. ``"json"``, ``"plot"``) up front.

    Raises OutputIsInputError, OutputExistsError (without ``--force``) or WriteError
    before any computation; two options naming the same file are refused too, and a
    ``--plot`` whose extension matplotlib cannot write (:func:`check_figure_format`).

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line; ``args.force`` (if present) allows replacing files.
    inputs : sequence of str or os.PathLike
        The command's input files, which no output may name.
    *options : str
        Attribute names of the output options in ``args`` (``"json"``, ``"plot"``,
        ...); an option that is ``None`` is not checked.

    Raises
    ------
    forcenet.errors.InputError
        When two options name the same file, or ``--plot`` has no figure extension.
    forcenet.errors.OutputIsInputError
        When an output is one of ``inputs``.
    forcenet.errors.OutputExistsError
        When an output exists and ``args.force`` is not set.
    forcenet.errors.WriteError
        When an output's directory cannot be written.
    """
    seen = {}
    for opt in options:
        path = getattr(args, opt, None)
        if path is None or to_stdout(path):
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
    """The file extensions matplotlib can save a figure as (``png``, ``pdf``, ...).

    Returns
    -------
    list of str
        The extensions without the dot, sorted.
    """
    from matplotlib.backend_bases import FigureCanvasBase

    return sorted(FigureCanvasBase.get_supported_filetypes())


def check_figure_format(path, *, option: str = "--plot") -> str:
    """Refuse a figure path whose extension matplotlib cannot write; return the format.

    The format follows the extension of ``path`` (the user's name, not a temporary
    file's); a missing or unknown extension is one line naming the path and the
    accepted extensions.

    Parameters
    ----------
    path : str or os.PathLike
        The figure file the user asked for.
    option : str, default "--plot"
        The option that gave ``path`` (named in the message).

    Returns
    -------
    str
        The format, the lower-case extension without the dot (``"png"``).

    Raises
    ------
    forcenet.errors.InputError
        When ``path`` has no extension or one matplotlib cannot write.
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
    """Refuse a seed that is not an integer >= 0 (numpy's generators need one).

    Parameters
    ----------
    value : object
        The seed to check; ``bool`` is refused.
    option : str, default "--seed"
        The option or key that gave ``value`` (named in the message).

    Returns
    -------
    int
        ``value`` unchanged.

    Raises
    ------
    forcenet.errors.InputError
        When ``value`` is not an ``int`` >= 0.
    """
    if isinstance(value, bool) or not isinstance(value, int) or value < 0:
        raise InputError(f"{option} must be an integer >= 0, got {value!r}")
    return value


def plain(x) -> str:
    """A number as plain text (``nan``, ``1.5``), never ``np.float64(1.5)``.

    Parameters
    ----------
    x : object
        A number (formatted with ``:g``), a string (returned as is) or anything else
        (its ``str``).

    Returns
    -------
    str
        The text.
    """
    if isinstance(x, str):
        return x
    try:
        return f"{float(x):g}"
    except (TypeError, ValueError):
        return str(x)


#: ``--json -`` (or ``--json`` alone): the JSON goes to standard output.
STDOUT = "-"
#: standard output as it was before :func:`forcenet.cli.main` moved the text of a
#: ``--json -`` run to stderr (None: not moved, use ``sys.stdout``)
_REAL_STDOUT = None


def add_json(parser, what: str = "the results") -> None:
    """The ``--json [PATH]`` option, one meaning in every command (``docs/cli.md``):
    ``what`` as JSON to PATH (atomically), or to stdout with ``-`` or no PATH, where the
    JSON is all stdout holds (the text goes to stderr).

    Parameters
    ----------
    parser : argparse.ArgumentParser
        The command's parser; gains ``--json``.
    what : str, default "the results"
        What the JSON holds (shown in the help).
    """
    parser.add_argument(
        "--json",
        nargs="?",
        const=STDOUT,
        default=None,
        metavar="PATH",
        help=f"write {what} as JSON to PATH; '-' or no PATH: to stdout, the text "
        "summary going to stderr",
    )


def to_stdout(path) -> bool:
    """True for the ``--json`` value meaning standard output.

    Parameters
    ----------
    path : str or os.PathLike or None
        A ``--json`` value.

    Returns
    -------
    bool
        Whether ``path`` is ``-`` (or the option given without a PATH).
    """
    return path is not None and os.fspath(path) == STDOUT


def deprecated(old: str, new: str) -> None:
    """One stderr line: the old spelling ``old`` still works, ``new`` is the current one.

    Parameters
    ----------
    old : str
        The deprecated spelling the user gave (``--normal-only``).
    new : str
        The spelling to use instead (``--which normal``).
    """
    print(f"forcenet: warning: {old} is deprecated; use {new}", file=sys.stderr)


def did_you_mean(word: str, candidates) -> str:
    """``"; did you mean 'x'?"`` for the closest of ``candidates`` to ``word`` (difflib),
    or ``""`` when none is close.

    Parameters
    ----------
    word : str
        What the user typed (a command, analysis or option name).
    candidates : iterable of str
        The accepted names.

    Returns
    -------
    str
        The hint to append to an error message, or ``""``.
    """
    import difflib

    close = difflib.get_close_matches(word, list(candidates), n=1, cutoff=0.6)
    return f"; did you mean {close[0]!r}?" if close else ""


def check_preset(name, option: str = "--preset") -> str:
    """Refuse (one line, with the closest name) a simulation preset that does not exist.

    Parameters
    ----------
    name : str
        The preset asked for.
    option : str, default "--preset"
        The option or key that gave ``name`` (named in the message).

    Returns
    -------
    str
        ``name`` unchanged.

    Raises
    ------
    forcenet.errors.InputError
        When ``name`` is not a key of :data:`sims.presets.PRESETS`.
    """
    from sims.presets import PRESETS

    if name not in PRESETS:
        raise InputError(
            f"{option} {name!r} is not a preset; expected one of {sorted(PRESETS)}"
            f"{did_you_mean(str(name), PRESETS)} (`forcenet simulate --list` describes them)"
        )
    return name


def add_progress(parser, *, quiet: str | None = None) -> None:
    """``--no-progress`` (no progress bar or lines) and ``--quiet`` (that, and no text
    but warnings, errors and the final line naming the outputs), one meaning in every
    command. ``quiet`` names what else ``--quiet`` leaves out; ``--quiet`` implies
    ``--no-progress`` (``args.no_progress`` is set).

    Parameters
    ----------
    parser : argparse.ArgumentParser
        The command's parser; gains the options it does not have yet.
    quiet : str, optional
        The help's description of what else ``--quiet`` leaves out; ``None``: "no
        summary beyond the final line".
    """
    if not any("--no-progress" in a.option_strings for a in parser._actions):
        parser.add_argument(
            "--no-progress",
            action="store_true",
            help="no progress bar or progress lines (the result lines still print)",
        )
    if not any("--quiet" in a.option_strings for a in parser._actions):
        parser.add_argument(
            "--quiet",
            action="store_true",
            help="--no-progress, and " + (quiet or "no summary beyond the final line"),
        )


def add_which(parser, what: str = "the analysis") -> None:
    """``--which total|normal``: the force magnitude ``what`` uses (total ``|f|``, the
    default, or the normal force ``fn``), one meaning in every command; the old
    ``--normal-only`` is kept as a deprecated spelling of ``--which normal``.

    Parameters
    ----------
    parser : argparse.ArgumentParser
        The command's parser; gains ``--which`` and ``--normal-only``.
    what : str, default "the analysis"
        What uses the force magnitude (shown in the help).
    """
    parser.add_argument(
        "--which",
        choices=("total", "normal"),
        default=None,
        help=f"force magnitude used by {what}: total |f| (default) or normal fn",
    )
    parser.add_argument(
        "--normal-only",
        action="store_true",
        help="deprecated spelling of --which normal",
    )


def resolve_which(args) -> None:
    """Fold the deprecated ``--normal-only`` into ``args.which`` (and back into
    ``args.normal_only`` for the commands that read it); one stderr line when used.

    Parameters
    ----------
    args : argparse.Namespace
        Parsed options; changed in place (nothing happens without both options).

    Raises
    ------
    forcenet.errors.InputError
        When ``--normal-only`` and ``--which total`` are both given.
    """
    if not hasattr(args, "normal_only") or not hasattr(args, "which"):
        return
    if args.normal_only:
        if args.which == "total":
            raise InputError("--normal-only and --which total contradict each other")
        deprecated("--normal-only", "--which normal")
        args.which = "normal"
    args.which = args.which or "total"
    args.normal_only = args.which == "normal"


def write_json(path, obj, **dumps) -> None:
    """Serialise ``obj`` first, then write it atomically (no truncated JSON, ever).

    Parameters
    ----------
    path : str or os.PathLike
        The JSON file to write (replaced by one rename).
    obj : object
        What to serialise; must be JSON-serialisable with ``dumps``.
    **dumps
        Keyword arguments of :func:`json.dumps` (``indent``, ``default``, ...).
    """
    text = json.dumps(obj, **dumps)
    if to_stdout(path):  # --json -: standard output
        out = _REAL_STDOUT if _REAL_STDOUT is not None else sys.stdout
        out.write(text + "\n")
        out.flush()
        return
    with atomic_open(path) as fh:
        fh.write(text)


def save_figure(fig_or_ax, path) -> None:
    """Save a figure atomically (temporary file with the same extension, then rename).

    Parameters
    ----------
    fig_or_ax : matplotlib.figure.Figure or matplotlib.axes.Axes
        The figure, or an axes of it.
    path : str or os.PathLike
        The figure file; its extension chooses the format.
    """
    from forcenet import plot

    with atomic_path(path) as tmp:
        plot.save(fig_or_ax, tmp)


def warn_threads(threads) -> str | None:
    """Print (and return) a warning when more threads are asked for than there are cores.

    Parameters
    ----------
    threads : int or None
        The ``--threads`` value; ``None`` means the default and is never warned about.

    Returns
    -------
    str or None
        The warning printed to stderr, or ``None`` when there is none.
    """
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
    """Re-raise forcenet errors with numpy reprs (``np.float64(8.99)``) as plain numbers.

    A context manager: ``with plain_numbers(): ...``.

    Yields
    ------
    None
        Control to the body of the ``with`` block.

    Raises
    ------
    forcenet.errors.ForcenetError
        A forcenet error raised in the block, of the same class, its message with
        ``np.float64(8.99)`` written ``8.99`` (other exceptions pass unchanged).
    """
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
    snapped, when none is: the message names ``what`` and the frames' range).

    Parameters
    ----------
    pressures : numpy.ndarray
        Pressure of every frame, N/m, shape ``(n_frames,)``.
    target : float
        The pressure asked for, N/m; finite and > 0.
    what : str
        The option or key that gave ``target`` (named in the message).
    tol : float, default P_TOL
        Largest relative distance ``|p - target| / target`` accepted.

    Returns
    -------
    int
        Index of the frame nearest to ``target``.

    Raises
    ------
    forcenet.errors.InputError
        When ``target`` is not a finite pressure > 0, or no frame is within ``tol``.
    """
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

    Parameters
    ----------
    path : str or os.PathLike
        The output directory (need not exist; its parent must).
    inputs : sequence of str or os.PathLike, default ()
        Input files the directory may not be or contain as an output.
    option : str, default "--out"
        The option that gave ``path`` (named in the message).

    Returns
    -------
    pathlib.Path
        The checked directory.

    Raises
    ------
    forcenet.errors.WriteError
        When the directory cannot be written (message prefixed with ``option``).
    forcenet.errors.OutputIsInputError
        When ``path`` is one of ``inputs``.
    """
    try:
        return Path(check_output(path, inputs=inputs, kind="dir", option=option))
    except WriteError as exc:  # "<dir>: write failed: <reason>" -> name the option too
        msg = str(exc).splitlines()[0]
        raise WriteError(f"{option} {msg}" if not msg.startswith(option) else msg) from None
