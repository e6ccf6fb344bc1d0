"""Staged multi-file outputs: a set of files made visible in one rename.

:class:`StagedDir` writes a set of files (a report's md, json, html and figures) into a
staging folder and switches the directory's visible set in one rename: every visible
name ``DIR/<name>`` is a symbolic link to ``.current/<name>`` and ``DIR/.current`` is a
symbolic link to one complete generation in ``DIR/.sets/``, so at every instant a
reader resolves either the entire old or the entire new set. Staging folders of dead
processes are removed by the next run.
"""

from __future__ import annotations

import contextlib
import os
import shutil
import tempfile
import time
from collections.abc import Iterable
from pathlib import Path

from forcenet._safeio._atomic import _fault_point, _fsync_dir, _fsync_file
from forcenet._safeio._common import dir_mode, display, make_dirs, pid_alive, write_error
from forcenet._safeio._lock import OutputLock
from forcenet.errors import FileFormatError, ForcenetError

__all__ = ["StagedDir"]


class StagedDir:
    """Write a set of files into a staging folder, then switch to it in one step.

    Parameters
    ----------
    out_dir : str or path-like
        The output directory (created with the umask's permissions). Files of
        ``out_dir`` that are not part of a staged set are never touched.
    legacy_names : iterable of str
        Names of a set written by an older forcenet as plain files (e.g. an old
        report's md, json and figures): they are adopted into the first generation
        so the switch stays all-or-nothing.

    Notes
    -----
    Layout: ``DIR/.sets/<pid>-<ns>/`` holds one complete generation,
    ``DIR/.current`` links to the live one and every visible ``DIR/<name>`` links to
    ``.current/<name>``. :meth:`commit` (1) links new names (they dangle until the
    switch: absent in the old set), (2) replaces ``.current`` with one
    ``os.replace``, (3) removes the links of names the new set lacks (dangling since
    the switch) and (4) the old generation. A kill after any step leaves either the
    whole old or the whole new set visible; the next run removes the leftovers.
    Nothing is followed out of ``DIR``: a ``.current`` that is not a link
    ``.sets/<generation>`` to a real folder, or a ``.sets`` that is a link, is refused
    (:meth:`check`); links at the visible names are replaced, never their targets.
    Without symbolic links (some network or FAT file systems) files are renamed one
    by one, the last-named file last.

    Examples
    --------
    >>> import os, tempfile
    >>> d = tempfile.mkdtemp()
    >>> with StagedDir(d) as st:
    ...     _ = (st.dir / "a.txt").write_text("new")
    ...     names = st.commit(last="a.txt")
    >>> open(os.path.join(d, "a.txt")).read(), os.path.islink(os.path.join(d, "a.txt"))
    ('new', True)
    """

    SETS = ".sets"
    CURRENT = ".current"

    def __init__(self, out_dir, *, legacy_names: Iterable[str] = ()):
        self._created = not os.path.lexists(os.fspath(out_dir))
        self.out = make_dirs(out_dir)
        self.legacy_names = set(legacy_names)
        self.committed = False
        self._lock = OutputLock(self.out, kind="dir").acquire()
        try:
            self._check_own_names()
            self.sets = make_dirs(self.out / self.SETS)
            self.cleanup()
            self.dir = Path(
                tempfile.mkdtemp(prefix=f"{os.getpid()}-{time.time_ns()}-", dir=self.sets)
            )
            os.chmod(self.dir, dir_mode())
        except ForcenetError:
            self._release_and_tidy()
            raise
        except OSError as exc:
            self._release_and_tidy()
            raise write_error(self.out, exc) from None
        except BaseException:
            self._release_and_tidy()
            raise

    # -- what is ours ------------------------------------------------------------------------
    def _generation_name(self) -> str | None:
        """The generation ``DIR/.current`` names, if it is one of ours, else None."""
        return _generation_name(self.out)

    def _check_own_names(self) -> None:
        StagedDir.check(self.out)

    @classmethod
    def check(cls, out_dir) -> None:
        """Refuse a ``DIR/.sets`` or ``DIR/.current`` that forcenet did not make.

        Both names are forcenet's bookkeeping: a symbolic link planted at ``.sets`` or a
        ``.current`` that does not point into ``.sets`` would make the cleanup follow a
        link out of ``DIR`` (and remove what it points to). Such a directory is refused,
        also with ``--force``; nothing is changed. Commands call this before they compute
        (the stage checks again under its lock).

        Parameters
        ----------
        out_dir : str or path-like
            The output directory (need not exist).

        Raises
        ------
        FileFormatError
            ``DIR/.sets`` is a link or not a directory, or ``DIR/.current`` is not a
            symbolic link ``.sets/<generation>`` to a real folder (the message names it
            and what it points to).
        """
        out = Path(os.fspath(out_dir))
        sets, cur = out / cls.SETS, out / cls.CURRENT
        hint = "remove it or choose another --out"
        if sets.is_symlink() or (os.path.lexists(sets) and not sets.is_dir()):
            what = (
                f"a symbolic link to {display(os.readlink(sets))}"
                if sets.is_symlink()
                else "not a directory"
            )
            raise FileFormatError(
                f"{display(sets)} is {what}, not forcenet's folder of report sets; refusing "
                f"to write through it ({hint})"
            )
        if not os.path.lexists(cur):
            return
        name = _generation_name(out)
        gen = sets / name if name else None
        if gen is None or (os.path.lexists(gen) and (gen.is_symlink() or not gen.is_dir())):
            what = (
                f"a symbolic link to {display(os.readlink(cur))}"
                if cur.is_symlink()
                else "not a symbolic link"
            )
            raise FileFormatError(
                f"{display(cur)} is {what}, not a link to one of forcenet's report sets in "
                f"{display(sets)}; refusing to replace it ({hint})"
            )

    # -- bookkeeping ------------------------------------------------------------------------
    def current(self) -> Path | None:
        """The live generation folder, or None before the first staged commit.

        Returns
        -------
        pathlib.Path or None
            ``DIR/.sets/<generation>`` named by the link ``DIR/.current``, if that is a
            real folder; None if the link is absent, dangling or not one of ours (no
            link is followed out of ``DIR``).
        """
        name = self._generation_name()
        if name is None:
            return None
        gen = self.out / self.SETS / name
        return gen if gen.is_dir() and not gen.is_symlink() else None

    def cleanup(self) -> list[str]:
        """Remove generations of dead processes that are not live, and old temp folders.

        Generations in ``DIR/.sets/`` of this process or of dead processes are removed
        unless ``.current`` points at them; so are ``.report-tmp-*`` folders of the
        pre-staging writer and the temporary links of a dead process's commit.

        Returns
        -------
        list of str
            Names of the removed folders (generations and ``.report-tmp-*``).

        Notes
        -----
        Only what forcenet makes is removed: real folders (never a symbolic link, nor
        what it points to) named ``<pid>-...`` inside a real ``DIR/.sets``, and the
        symbolic links ``.<name>.<pid>-<random>.link.tmp`` (pointing into ``.current`` or
        ``.sets``) and ``.symlink-probe.<pid>`` (pointing at ``.``) of a dead process.
        """
        removed = []
        cur = self.current()
        sets_ok = self.sets.is_dir() and not self.sets.is_symlink()
        for d in self.sets.iterdir() if sets_ok else ():
            pid = d.name.split("-", 1)[0]
            if d.is_symlink() or not d.is_dir() or d == cur or not pid.isdigit():
                continue
            if int(pid) == os.getpid() or not pid_alive(int(pid)):
                shutil.rmtree(d, ignore_errors=True)
                removed.append(d.name)
        for d in self.out.glob(".report-tmp-*"):  # folders of the pre-staging writer
            if d.is_dir() and not d.is_symlink():
                shutil.rmtree(d, ignore_errors=True)
                removed.append(d.name)
        for d in [*self.out.glob(".*.link.tmp"), *self.out.glob(".symlink-probe.*")]:
            try:
                target = os.readlink(d)
            except OSError:
                continue  # not a link: not ours
            if d.name.endswith(".link.tmp"):  # .<name>.<pid>-<random>.link.tmp
                pid = d.name[: -len(".link.tmp")].rsplit(".", 1)[-1].split("-", 1)[0]
                ours = target.startswith((self.CURRENT + os.sep, self.SETS + os.sep))
            else:  # .symlink-probe.<pid> -> .
                pid, ours = d.name.rsplit(".", 1)[-1], target == "."
            if ours and pid.isdigit() and not pid_alive(int(pid)):
                with contextlib.suppress(OSError):
                    d.unlink()
        return removed

    def _link(self, name: str, target: str) -> None:
        """Make ``DIR/name`` a symbolic link to ``target`` in one rename.

        The new link is made under a fresh name ``.<name>.<pid>-<random>.link.tmp``
        (never one that exists: nothing is removed to make room) and renamed onto
        ``DIR/name``; a link already there is replaced, never what it points to.
        """
        while True:
            tmp = self.out / f".{name}.{os.getpid()}-{os.urandom(4).hex()}.link.tmp"
            try:
                os.symlink(target, tmp)
                break
            except FileExistsError:
                continue
        try:
            os.replace(tmp, self.out / name)
        except BaseException:
            with contextlib.suppress(OSError):
                tmp.unlink()
            raise

    def _is_link_to(self, name: str, target: str) -> bool:
        try:
            return os.readlink(self.out / name) == target
        except OSError:
            return False

    def _adopt_legacy(self, names: set[str]) -> None:
        """Turn plain files of the set (an older writer's, or a killed adoption's) into
        links into the live generation, without a visible change."""
        gen = self.current()
        live = {p.name for p in gen.iterdir()} if gen is not None and gen.is_dir() else set()
        plain = sorted(
            n
            for n in names | self.legacy_names | live
            if (self.out / n).is_file() and not (self.out / n).is_symlink()
        )
        if not plain:
            return
        fresh = gen is None
        if fresh:
            gen = Path(
                tempfile.mkdtemp(prefix=f"{os.getpid()}-{time.time_ns()}-legacy-", dir=self.sets)
            )
            os.chmod(gen, dir_mode())
        for n in plain:
            if not (gen / n).exists():
                try:
                    os.link(self.out / n, gen / n)
                except OSError:
                    shutil.copy2(self.out / n, gen / n)
        _fsync_dir(gen)
        if fresh:
            self._link(self.CURRENT, os.path.join(self.SETS, gen.name))
            _fault_point("adopt: switch .current to the old set")
        for n in plain:
            self._link(n, os.path.join(self.CURRENT, n))
            _fault_point(f"adopt: link {n}")

    # -- the switch -------------------------------------------------------------------------
    def commit(self, *, last: str | None = None) -> list[str]:
        """Make the staged files the visible set of the directory in one step.

        Parameters
        ----------
        last : str, optional
            Without symbolic links, the name renamed last (e.g. the JSON index).

        Returns
        -------
        list of str
            The visible names of the new set.

        Raises
        ------
        FileFormatError
            A real folder (not a link) is at a name of the set; nothing is changed.
        WriteError
            An OS error; the old set stays visible and complete.
        """
        names = sorted(
            p.name for p in self.dir.iterdir() if p.is_file() and not p.name.startswith(".")
        )
        for n in names:  # a folder where the set has a file is never replaced
            p = self.out / n
            if p.is_dir() and not p.is_symlink():
                raise FileFormatError(
                    f"{display(p)} is a directory; the set would replace it by its file "
                    f"{n}: move it away or choose another --out"
                )
        try:
            for n in names:
                _fsync_file(self.dir / n)
            _fsync_dir(self.dir)
            try:
                probe = self.out / f".symlink-probe.{os.getpid()}"
                os.symlink(".", probe)
                probe.unlink()
            except OSError:
                return self._commit_plain(names, last)
            self._adopt_legacy(set(names))
            old = self.current()
            old_names = {p.name for p in old.iterdir()} if old is not None else set()
            for n in names:
                if not self._is_link_to(n, os.path.join(self.CURRENT, n)):
                    self._link(n, os.path.join(self.CURRENT, n))
                    _fault_point(f"link {n}")
            self._link(self.CURRENT, os.path.join(self.SETS, self.dir.name))
            self.committed = True
            _fault_point("switch .current to the new set")
            _fsync_dir(self.out)
            for n in sorted(old_names - set(names)):
                if self._is_link_to(n, os.path.join(self.CURRENT, n)):
                    (self.out / n).unlink()
                    _fault_point(f"unlink {n}")
            if old is not None and old.name != self.dir.name:
                shutil.rmtree(old, ignore_errors=True)
                _fault_point("remove the old set")
        except OSError as exc:
            raise write_error(self.out, exc) from None
        return names

    def _commit_plain(self, names: list[str], last: str | None) -> list[str]:
        order = [n for n in names if n != last] + ([last] if last in names else [])
        for n in order:
            os.replace(self.dir / n, self.out / n)
            _fault_point(f"replace {n}")
        self.committed = True
        shutil.rmtree(self.dir, ignore_errors=True)
        return names

    def discard(self) -> None:
        """Remove the staging folder (nothing visible changes) and drop the lock.

        Without a commit, an emptied ``DIR/.sets`` is removed too, and so is ``DIR``
        itself when this stage created it and nothing else is in it: a failed first
        write leaves nothing behind.
        """
        if not self.committed:
            if getattr(self, "dir", None) is not None:
                shutil.rmtree(self.dir, ignore_errors=True)
            self._release_and_tidy()
        else:
            self._lock.release()

    def _release_and_tidy(self) -> None:
        """Drop the lock; remove an empty ``.sets`` and an empty ``DIR`` this stage made."""
        if not os.path.lexists(self.out / self.CURRENT):
            with contextlib.suppress(OSError):
                os.rmdir(self.out / self.SETS)  # only if empty
        self._lock.release()
        if self._created:
            with contextlib.suppress(OSError):
                os.rmdir(self.out)  # only if empty (another writer's lock file keeps it)

    def close(self) -> None:
        """Drop the directory lock (after :meth:`commit`, or to abandon the stage)."""
        self.discard()

    def __enter__(self) -> StagedDir:
        return self

    def __exit__(self, exc_type, *rest) -> None:
        self.discard()


def _generation_name(out: Path) -> str | None:
    """The generation ``out/.current`` names, if the link is one of ours, else None.

    Ours: ``.current`` is a symbolic link whose text is ``.sets/<name>`` (one plain
    name, as :meth:`StagedDir.commit` writes it).
    """
    try:
        target = os.readlink(out / StagedDir.CURRENT)
    except OSError:
        return None
    head, _, name = target.partition(os.sep)
    if head != StagedDir.SETS or not name or os.sep in name or name in (".", ".."):
        return None
    return name
