"""Progress display shared by the long-running commands: a tqdm bar on a terminal,
a few plain lines otherwise.

A tqdm bar redraws itself many times a second; written to a file or a pipe
(``make demo > log``, a batch job's output) every redraw ends up in the log (about
800 lines for the quick preset). :func:`progress_bar` therefore returns a tqdm bar
only when the output stream is a terminal, and otherwise a :class:`LineProgress`
with the same small interface (``update``, ``set_postfix_str``, ``close``,
iteration, context manager) that prints one plain line when it starts, at most one
every ``interval`` seconds while it runs, and one when it ends.
``FORCENET_PROGRESS=bar`` / ``lines`` / ``off`` overrides the choice.
"""

from __future__ import annotations

import contextlib
import os
import sys
import threading
import time

__all__ = ["LineProgress", "compile_notice", "expect", "progress_bar"]

_MODES = ("bar", "lines", "off")


class LineProgress:
    """Plain-line progress: at most one line per ``interval`` seconds.

    Parameters
    ----------
    iterable : iterable, optional
        Wrapped iterable (as ``tqdm(iterable)``).
    total : int, optional
        Number of units of work.
    desc : str
        Label at the start of each line.
    unit : str
        Name of one unit of work.
    interval : float, s
        Smallest time between two progress lines (the first and last always print).
    file : file-like, optional
        Output stream (default ``sys.stderr``).
    disable : bool
        Print nothing.
    **_ignored
        Other tqdm keywords (``leave``, ``position``, ...), accepted and unused.

    Examples
    --------
    >>> import io
    >>> out = io.StringIO()
    >>> with LineProgress(total=3, desc="run", unit="state", file=out) as bar:
    ...     for _ in range(3):
    ...         bar.update()
    >>> print(out.getvalue().splitlines()[-1].split(" in ")[0])
    run: 3/3 state done
    """

    def __init__(
        self,
        iterable=None,
        *,
        total=None,
        desc: str = "",
        unit: str = "it",
        interval: float = 60.0,
        file=None,
        disable: bool = False,
        **_ignored,
    ):
        self.iterable = iterable
        if total is None and iterable is not None and hasattr(iterable, "__len__"):
            total = len(iterable)
        self.total = total
        self.desc = desc
        self.unit = unit
        self.interval = float(interval)
        self.file = file if file is not None else sys.stderr
        self.disable = bool(disable)
        self.n = 0
        self.postfix = ""
        self._t0 = time.monotonic()
        self._last = self._t0
        self._closed = False
        self.expected = EXPECTED.pop(desc, None) if desc else None
        self._line("started" + (f" (expected ~{self.expected:.0f} s)" if self.expected else ""))

    def _count(self) -> str:
        return f"{self.n}/{self.total}" if self.total is not None else str(self.n)

    def _line(self, what: str) -> None:
        if self.disable:
            return
        words = [f"{self.desc}: {self._count()} {self.unit}"]
        if what:
            words.append(what)
        if self.postfix:
            words.append(f"[{self.postfix}]")
        el = time.monotonic() - self._t0
        eta = ""
        if not what and self.total and 0 < self.n < self.total:  # a progress line
            eta = f", about {el / self.n * (self.total - self.n):.0f} s left"
        elif not what and self.n == 0 and self.expected:  # nothing done yet: the measurement
            eta = f", about {max(self.expected - el, 0.0):.0f} s left (expected)"
        print(" ".join(words) + f" in {el:.0f} s{eta}", file=self.file, flush=True)

    def _maybe(self) -> None:
        now = time.monotonic()
        if now - self._last >= self.interval:
            self._last = now
            self._line("")

    def update(self, n: int = 1) -> None:
        """Count more units of work done.

        Parameters
        ----------
        n : int
            Units done since the last call.
        """
        self.n += n
        self._maybe()

    def set_postfix_str(self, s: str = "", refresh: bool = True) -> None:
        """Set the text shown after the count on the next line.

        Parameters
        ----------
        s : str
            The text.
        refresh : bool
            Accepted for tqdm compatibility (lines are printed at the interval).
        """
        self.postfix = str(s)
        self._maybe()

    def write(self, s: str) -> None:
        """Print a message line (as ``tqdm.write``).

        Parameters
        ----------
        s : str
            The message.
        """
        if not self.disable:
            print(s, file=self.file, flush=True)

    def close(self) -> None:
        """Print the final line (once)."""
        if not self._closed:
            self._closed = True
            self._line("done")

    def __iter__(self):
        for x in self.iterable:
            yield x
            self.update()
        self.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
        return False


def _mode(file) -> str:
    env = os.environ.get("FORCENET_PROGRESS", "").strip().lower()
    if env in _MODES:
        return env
    try:
        return "bar" if file.isatty() else "lines"
    except (AttributeError, ValueError):
        return "lines"


def progress_bar(iterable=None, *, disable: bool = False, file=None, **kw):
    """A tqdm bar on a terminal, a :class:`LineProgress` otherwise.

    Parameters
    ----------
    iterable : iterable, optional
        Wrapped iterable.
    disable : bool
        No output at all.
    file : file-like, optional
        Output stream (default ``sys.stderr``).
    **kw
        tqdm keywords (``total``, ``desc``, ``unit``, ``leave``, ``position``, ...);
        the line display uses ``total``, ``desc``, ``unit``.

    Returns
    -------
    tqdm.tqdm or LineProgress
    """
    stream = file if file is not None else sys.stderr
    mode = "off" if disable else _mode(stream)
    if mode == "bar":
        from tqdm.auto import tqdm

        expected = EXPECTED.pop(kw.get("desc"), None) if kw.get("desc") else None
        if expected:
            _message(f"{kw['desc']}: expected ~{expected:.0f} s", stream)

        return _ticking(tqdm)(iterable, file=stream, **kw)
    return LineProgress(iterable, file=stream, disable=(mode == "off"), **kw)


#: Expected run time (s) of the next bar or line display with this ``desc``, set by a
#: command that knows it (``forcenet simulate``: the preset's measured run time); the
#: display shows it when it starts, i.e. only once the run really begins.
EXPECTED: dict = {}


def expect(desc: str, seconds: float) -> None:
    """Announce that the next progress display labelled ``desc`` should take ``seconds``.

    Parameters
    ----------
    desc : str
        The label of the display (``progress_bar(desc=...)``).
    seconds : float, s
        The expected duration, from a measurement.
    """
    EXPECTED[desc] = float(seconds)


#: Seconds between two redraws of an idle bar (its elapsed time keeps moving).
TICK = 1.0
_TICKING: dict = {}


def _ticking(cls):
    """``cls`` (a tqdm class) with a daemon thread that redraws the bar every
    :data:`TICK` seconds, so that the elapsed time moves while one long unit of work
    (a preparation, a compilation) runs without an update."""
    if cls in _TICKING:
        return _TICKING[cls]

    class Ticking(cls):
        def __init__(self, *args, **kw):
            super().__init__(*args, **kw)
            self._tick_stop = threading.Event()
            if not self.disable:
                threading.Thread(target=self._tick, daemon=True).start()

        def _tick(self):
            while not self._tick_stop.wait(TICK):
                try:
                    self.refresh()
                except Exception:  # noqa: BLE001 - a closed stream: stop redrawing
                    return

        def close(self):
            stop = getattr(self, "_tick_stop", None)
            if stop is not None:
                stop.set()
            super().close()

    Ticking.__name__ = Ticking.__qualname__ = cls.__name__
    Ticking.__module__ = cls.__module__  # a tqdm bar, one redraw thread more
    _TICKING[cls] = Ticking
    return Ticking


def _message(text: str, file) -> None:
    """One message line on ``file`` that does not break a tqdm bar drawn there."""
    try:
        from tqdm import tqdm

        tqdm.write(text, file=file)
    except ImportError:  # pragma: no cover - tqdm is a dependency
        print(text, file=file, flush=True)


@contextlib.contextmanager
def compile_notice(*, file=None, disable: bool = False, what: str = "the engine"):
    """Say so when numba compiles during the block (the first run after an install or
    an upgrade; later runs load the compiled kernels from numba's cache).

    Prints ``compiling the engine (first run after an install or update) ...`` when the
    first compilation starts, and ``compiled the engine in T s`` when the block ends.
    The yielded dict's ``"compile_s"`` holds the seconds spent compiling (0 when all
    came from the cache).

    Parameters
    ----------
    file : file-like, optional
        Output stream (default ``sys.stderr``).
    disable : bool
        Print nothing (the time is still measured).
    what : str
        What is compiled, for the messages.

    Yields
    ------
    dict
        ``{"compile_s": float}``, filled in as the block runs.
    """
    stream = file if file is not None else sys.stderr
    state = {"compile_s": 0.0, "depth": 0, "t0": 0.0, "t_first": None}
    try:
        from numba.core import event
    except ImportError:  # no numba: nothing compiles
        yield state
        return

    class _Listener(event.Listener):
        def on_start(self, ev):
            if state["depth"] == 0:
                state["t0"] = time.monotonic()
                if state["t_first"] is None:
                    state["t_first"] = state["t0"]
                    if not disable:
                        _message(
                            f"compiling {what} (first run after an install or update) ...", stream
                        )
            state["depth"] += 1

        def on_end(self, ev):
            state["depth"] = max(0, state["depth"] - 1)
            if state["depth"] == 0:
                state["compile_s"] += time.monotonic() - state["t0"]

    with event.install_listener("numba:compile", _Listener()):
        yield state
    if state["t_first"] is not None and not disable:
        _message(f"compiled {what} in {state['compile_s']:.0f} s", stream)
