"""``forcenet convert OUT.gsd --lammps ATOMS PAIRS | --csv DIR... | --from yade|pegs FILE...``:
other codes' data to GSD."""

from __future__ import annotations

import os

import numpy as np

from forcenet._safeio import OutputLock, check_output
from forcenet.cli._common import plain


def register(subparsers) -> None:
    """Add the ``convert`` command and its options to the command-line parser.

    Parameters
    ----------
    subparsers : argparse._SubParsersAction
        The sub-parsers of ``forcenet``'s commands
        (:func:`forcenet.cli.build_parser`); gains ``convert``, whose ``func`` default
        is :func:`run`.
    """
    p = subparsers.add_parser(
        "convert",
        help="turn LAMMPS granular dumps or CSV frames into a forcenet trajectory",
        description="Read LAMMPS granular output (a `dump custom` atom file and a `dump "
        "local` pair file, see forcenet.io.lammps) or CSV frame directories (the layout of "
        "`forcenet export --out`) and write them as one forcenet GSD trajectory, which every "
        "other command reads. OUT is written completely or not at all.",
    )
    _add_sources(p)
    _add_reading_options(p)
    _add_unit_options(p)
    _add_frame_options(p)
    p.add_argument("--force", action="store_true", help="overwrite OUT if it exists")
    p.set_defaults(func=run)


def _add_sources(p) -> None:
    """OUT and the input files, one of --lammps, --csv, --from."""
    p.add_argument(
        "out",
        metavar="OUT.gsd",
        nargs="?",
        help="trajectory file to write; give it before --lammps/--csv/--from, which take "
        "every name after them as an input",
    )
    src = p.add_mutually_exclusive_group(required=True)
    src.add_argument(
        "--lammps",
        nargs=2,
        metavar=("ATOMS", "PAIRS"),
        help="LAMMPS atom dump and pair (dump local) file",
    )
    src.add_argument(
        "--csv",
        nargs="+",
        metavar="DIR",
        help="CSV frame directories, one frame each, in this order",
    )
    src.add_argument(
        "--from",
        dest="from_",
        nargs="+",
        metavar=("FORMAT", "FILE"),
        help="'yade SPHERES.vtk INTRS.vtk CELL.vtk [...]' (yade.export.VTKExporter files, "
        "one state per triple, see forcenet.io.yade) or 'pegs SOLVED.mat [...]' (PeGS "
        "solver output, one image each, see forcenet.io.pegs) or 'hoomd FILE.gsd [...]' "
        "(plain HOOMD-blue GSD files of 2D discs: contacts from the overlapping discs, "
        "forces from the linear law fn = kn * overlap with --param kn=N_PER_M, ft = 0; "
        "see forcenet.io.hoomd)",
    )


def _add_reading_options(p) -> None:
    """--param and --pair-columns: what the input files hold besides the arrays."""
    p.add_argument(
        "--param",
        action="append",
        metavar="KEY=VALUE",
        help="contact-law parameter stored with --from frames (E in Pa, kt_ratio, mu), "
        "read by forcenet.stiffness and `forcenet simulate --from` (repeatable)",
    )
    p.add_argument(
        "--pair-columns",
        metavar="ROLES",
        help="comma-separated role of every pair-dump column (id1,id2,force,fx,"
        "fy,ftx,fty; other names are ignored); default: the documented layout "
        "'index,id1,id2,force,fx,fy,ftx,fty' or the header's own names",
    )


def _add_unit_options(p) -> None:
    """The input's length, force and time units and the LAMMPS time step."""
    p.add_argument(
        "--length-scale",
        type=float,
        default=None,
        metavar="F",
        help="length unit in m (LAMMPS, YADE: default 1, SI; PeGS: metres per pixel, "
        "default from the discs' rm / r)",
    )
    p.add_argument(
        "--force-scale",
        type=float,
        default=None,
        metavar="F",
        help="LAMMPS force unit in N (default 1)",
    )
    p.add_argument(
        "--time-scale",
        type=float,
        default=None,
        metavar="F",
        help="LAMMPS time unit in s (default 1)",
    )
    p.add_argument(
        "--timestep",
        type=float,
        default=None,
        metavar="DT",
        help="LAMMPS time step, to compute times from step counts",
    )


def _add_frame_options(p) -> None:
    """Per-frame policies: attractive pairs, sliding flags, the CSV box, unmatched steps."""
    p.add_argument(
        "--attractive",
        choices=("error", "drop", "clip"),
        default=None,
        help="pairs with a negative normal force: fail (default), drop, or fn = 0",
    )
    p.add_argument(
        "--friction",
        type=float,
        default=None,
        metavar="MU",
        help="flag contacts with |ft| >= MU fn as sliding",
    )
    p.add_argument(
        "--box",
        type=float,
        nargs="+",
        metavar="L",
        help="Lx Ly [xy] for CSV directories without frame.json",
    )
    p.add_argument(
        "--unmatched-steps",
        choices=("error", "drop"),
        default=None,
        help="LAMMPS time steps in only one of the two dumps: fail naming them (default) "
        "or keep the common steps with a warning",
    )


#: The options each source reads (``--force`` and OUT apply to all); any other option
#: given with that source is refused rather than silently ignored.
APPLIES = {
    "lammps": {
        "pair_columns",
        "length_scale",
        "force_scale",
        "time_scale",
        "timestep",
        "attractive",
        "friction",
        "unmatched_steps",
    },
    "csv": {"box"},
    "yade": {"param", "length_scale", "force_scale", "time_scale", "friction"},
    "pegs": {"param", "length_scale"},
    "hoomd": {"param", "length_scale"},
}
_DEFAULTS = {
    "force_scale": 1.0,
    "time_scale": 1.0,
    "attractive": "error",
    "unmatched_steps": "error",
}
# every source option, in one fixed order (the union of APPLIES)
_SOURCE_OPTIONS = tuple(sorted(set().union(*APPLIES.values())))
_SOURCE = {
    "lammps": "--lammps",
    "csv": "--csv",
    "yade": "--from yade",
    "pegs": "--from pegs",
    "hoomd": "--from hoomd",
}


def _flag(dest: str) -> str:
    return "--" + dest.replace("_", "-")


def _check_options(args) -> dict:
    """Refuse bad and inapplicable options before anything is read; fill the defaults.

    Returns the ``--param`` values as a dict.
    """
    from forcenet.errors import InputError

    if args.out is None:
        src = "--csv DIR..." if args.csv else "--from FORMAT FILE..." if args.from_ else "--lammps"
        raise InputError(
            "OUT.gsd is missing: give it before the sources, e.g. `forcenet convert "
            f"OUT.gsd {src}` (every name after --csv or --from is read as an input)"
        )
    if args.lammps:
        source = "lammps"
    elif args.csv:
        source = "csv"
    else:
        source = str(args.from_[0]).lower()
        if source not in ("yade", "pegs", "hoomd"):
            from forcenet.cli._common import did_you_mean

            raise InputError(
                f"--from: unknown format {args.from_[0]!r}"
                f"{did_you_mean(source, ('yade', 'pegs', 'hoomd'))} (expected yade, pegs or "
                "hoomd)"
            )
    for dest in _SOURCE_OPTIONS:
        value = getattr(args, dest)
        if value is not None and dest not in APPLIES[source]:
            shown = " ".join(map(plain, value)) if isinstance(value, list) else plain(value)
            raise InputError(
                f"{_flag(dest)} {shown} does not apply to {_SOURCE[source]} input (options "
                f"of {_SOURCE[source]}: "
                + ", ".join(sorted(_flag(d) for d in APPLIES[source]))
                + ")"
            )
    for dest, value in _DEFAULTS.items():
        if getattr(args, dest) is None:
            setattr(args, dest, value)
    for dest in ("length_scale", "force_scale", "time_scale", "timestep"):
        v = getattr(args, dest)
        if v is not None and not (np.isfinite(v) and v > 0):
            raise InputError(f"{_flag(dest)} must be a finite number > 0, got {plain(v)}")
    if args.friction is not None and not (np.isfinite(args.friction) and args.friction >= 0):
        raise InputError(f"--friction must be a finite number >= 0, got {plain(args.friction)}")
    if args.box is not None:
        if len(args.box) not in (2, 3):
            raise InputError(f"--box takes Lx Ly [xy], got {len(args.box)} value(s)")
        text = " ".join(plain(v) for v in args.box)
        if not all(np.isfinite(args.box)) or min(args.box[:2]) <= 0:
            raise InputError(
                f"--box {text}: expected finite lengths Lx, Ly > 0 m (and a finite tilt xy)"
            )
    if args.pair_columns is not None:
        roles = [r.strip() for r in args.pair_columns.split(",")]
        known = {"id1", "id2", "force", "fx", "fy", "ftx", "fty"}
        if not {"id1", "id2"} <= set(roles) or "" in roles:
            raise InputError(
                f"--pair-columns {args.pair_columns!r}: expected comma-separated roles "
                f"naming at least id1 and id2 (roles: {', '.join(sorted(known))})"
            )
    return _parse_params(args.param)


def _parse_params(items) -> dict:
    """``--param KEY=NUMBER`` items as a dict (finite numbers, non-empty keys)."""
    from forcenet.errors import InputError

    params = {}
    for item in items or []:
        key, sep, val = item.partition("=")
        if not sep or not key.strip():
            raise InputError(f"--param expects KEY=NUMBER, got {item!r}")
        try:
            v = float(val)
        except ValueError:
            raise InputError(f"--param {item}: expected KEY=NUMBER, got value {val!r}") from None
        if not np.isfinite(v):
            raise InputError(f"--param {item}: expected a finite number, got {val!r}")
        params[key.strip()] = v
    return params


def run(args) -> int:
    """Run ``forcenet convert`` on parsed options.

    Parameters
    ----------
    args : argparse.Namespace
        The options of the parser :func:`register` defines.

    Returns
    -------
    int
        The exit status, 0 on success (:func:`forcenet.cli.main` turns errors into 2).
    """
    params = _check_options(args)
    inputs = [*(args.lammps or []), *(getattr(args, "from_", None) or [])[1:]]
    for d in args.csv or []:
        inputs += [os.path.join(d, n) for n in ("particles.csv", "contacts.csv", "frame.json")]
    check_output(args.out, inputs=inputs, force=args.force, option="OUT")
    # one writer per OUT for the whole run; OUT's existence is checked again under the
    # lock, so of two runs to one OUT without --force exactly one writes it
    with OutputLock(args.out):
        check_output(args.out, inputs=inputs, force=args.force, option="OUT")
        snaps = _read_sources(args, params)
        _write(args.out, snaps)
    n = sorted({s.n_particles for s in snaps})
    m = [len(s.contacts) for s in snaps]
    print(
        f"wrote {len(snaps)} frame(s) to {args.out}: N={n[0] if len(n) == 1 else n}, "
        f"contacts {min(m)}..{max(m)}"
    )
    return 0


def _write(out: str, snaps) -> None:
    """Write ``snaps`` to ``out`` atomically; a failed frame is one WriteError line
    that says what became of ``out`` (unchanged, or never created)."""
    from forcenet._safeio import atomic_path, display, write_error
    from forcenet.errors import FileFormatError, WriteError
    from forcenet.io.gsd import TrajectoryWriter

    before = _frames_of(out)
    with atomic_path(out) as tmp:
        with TrajectoryWriter(tmp, "w") as w:
            for k, s in enumerate(snaps):
                try:
                    w.append(s)
                except FileFormatError as exc:
                    cause = exc.__context__
                    if not isinstance(cause, OSError):
                        raise
                    reason = str(write_error(out, cause)).split(": write failed: ", 1)[-1]
                    kept = (
                        f"{display(out)} was not created"
                        if before is None
                        else f"the existing {display(out)} is unchanged"
                        + (f" ({before} frame(s))" if before >= 0 else "")
                    )
                    raise WriteError(
                        f"{display(out)}: write failed: {reason} (at frame {k} of "
                        f"{len(snaps)}); {kept}"
                    ) from None


def _frames_of(path: str) -> int | None:
    """Frames of an existing trajectory (-1 if unreadable), None if there is no file."""
    import forcenet

    if not os.path.lexists(path):
        return None
    try:
        with forcenet.open(path) as t:
            return len(t)
    except Exception:  # noqa: BLE001 - only named in a message
        return -1


def _read_sources(args, params: dict) -> list:
    """The frames of the sources, checked against their boxes."""
    from forcenet.errors import InputError
    from forcenet.io.csv import read_csv
    from forcenet.io.lammps import read_lammps

    if args.lammps:
        roles = None
        if args.pair_columns:
            roles = tuple(r.strip() for r in args.pair_columns.split(","))
        snaps = read_lammps(
            *args.lammps,
            pair_columns=roles,
            length_scale=1.0 if args.length_scale is None else args.length_scale,
            force_scale=args.force_scale,
            time_scale=args.time_scale,
            timestep=args.timestep,
            attractive=args.attractive,
            friction=args.friction,
            unmatched=args.unmatched_steps,
        )
    elif args.from_:
        snaps = _read_from(args, params)
    else:
        snaps = [_read_csv_dir(read_csv, d, args.box) for d in args.csv]
    for k, s in enumerate(snaps):  # a box smaller than the particles: porosity < 0
        solid = float(np.pi * np.sum(s.radii**2))
        if solid > s.box.area:
            given = f"--box {' '.join(plain(v) for v in args.box)}" if args.box else "the box"
            raise InputError(
                f"{given} of frame {k} ({s.box.Lx:.6g} x {s.box.Ly:.6g} m) is smaller than the "
                f"particles' total area {solid:.6g} m^2 (porosity {1 - solid / s.box.area:.5g})"
            )
    return snaps


def _read_csv_dir(read_csv, directory, box):
    """One CSV frame; the library's "pass box=" hint becomes the option to give."""
    from forcenet.errors import InputError

    try:
        return read_csv(directory, box=box)
    except InputError as exc:
        msg = str(exc)
        if "pass box=" in msg:
            raise InputError(msg.replace("pass box=(Lx, Ly)", "give --box Lx Ly [xy]")) from None
        raise


def _read_from(args, params: dict) -> list:
    """Frames of ``--from FORMAT FILE...`` (YADE VTK triples or PeGS .mat files)."""
    from forcenet.errors import InputError

    fmt, files = args.from_[0].lower(), args.from_[1:]
    if fmt == "yade":
        from forcenet.io.yade import read_yade

        if not files or len(files) % 3:
            raise InputError(
                f"--from yade takes SPHERES INTRS CELL per state (VTKExporter files), got "
                f"{len(files)} file(s)"
            )
        return [
            read_yade(
                *files[k : k + 3],
                length_scale=1.0 if args.length_scale is None else args.length_scale,
                force_scale=args.force_scale,
                time_scale=args.time_scale,
                friction=args.friction,
                params=params or None,
                step=k // 3,
            )
            for k in range(0, len(files), 3)
        ]
    if fmt == "pegs":
        from forcenet.io.pegs import read_pegs

        if not files:
            raise InputError("--from pegs takes one or more PeGS *_solved.mat files")
        return [
            read_pegs(f, length_scale=args.length_scale, params=params or None, step=k)
            for k, f in enumerate(files)
        ]
    if fmt == "hoomd":
        from forcenet.io.hoomd import read_hoomd

        if not files:
            raise InputError("--from hoomd takes one or more HOOMD GSD files")
        if "kn" not in params:
            raise InputError(
                "--from hoomd needs --param kn=N_PER_M: HOOMD files hold no contact forces, "
                "so they come from the linear law fn = kn * overlap (ft = 0)"
            )
        kn = params.pop("kn")
        if not kn > 0:
            raise InputError(f"--param kn={plain(kn)}: expected a stiffness > 0 N/m")
        snaps = []
        for f in files:
            snaps += read_hoomd(
                f,
                kn=kn,
                length_scale=1.0 if args.length_scale is None else args.length_scale,
                params=params or None,
            )
        return snaps
    raise InputError(f"--from: unknown format {fmt!r}; expected yade, pegs or hoomd")
