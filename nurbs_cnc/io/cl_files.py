"""Cutter-location (CL) files -> :class:`CLData`: CSV, APT CLDATA and G-code linear moves.

    cl = read_cl("part.apt")                  # format from the extension or the content
    cl.positions (M + 1, 3) mm, cl.tool_axes (M + 1, 3) or None, cl.lines (M + 1,) file lines

Formats
-------
``csv``
    One point per line, ``x y z`` or ``x y z i j k`` (separators: comma, semicolon, tab or
    spaces). ``#`` starts a comment; a comment ``# units: inch`` (or ``mm``) sets the units. An
    optional header line names the columns (``x,y,z,i,j,k`` in any order).
``apt``
    APT / CLDATA statements: ``GOTO/x,y,z[,i,j,k]`` (a point), ``UNITS/MM|INCHES`` (for the
    statements after it), ``TLAXIS/i,j,k`` (tool axis of later 3-value GOTOs), ``$`` at the end
    of a line continues the statement, ``$$`` starts a comment. Statements that do not move the
    tool (PARTNO, CUTTER, FEDRAT, SPINDL, COOLNT, RAPID, MULTAX, LOADTL, PPRINT, FROM, END, FINI,
    ...) are skipped; a motion the fitter cannot take (CIRCLE, GOFWD, ...) is an error.
``gcode``
    ``G00`` / ``G01`` linear moves with ``X Y Z`` and either ``I J K`` (the tool axis; X Y Z
    are then the tool tip in the workpiece frame) or ``A C`` rotary words in degrees (X Y Z A C
    are then machine axes, converted to tool tip and axis by the machine's forward kinematics,
    Eq. 4.27-4.42). ``G20`` / ``G21`` inch / mm, ``G90`` / ``G91`` absolute / incremental; ``( )``
    and ``;`` comments; N, F, S, T, M, H, D words are ignored. Arcs (G02/G03) and other motion
    codes are errors.

Every error names the file and line. Positions are converted to mm; tool axes are kept as
given (any non-zero length).
"""
from __future__ import annotations

import math
import re
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from nurbs_cnc.core.errors import InputError

__all__ = ["CLData", "FORMATS", "detect_format", "read_cl", "parse_cl", "parse_csv", "parse_apt", "parse_gcode",
           "format_csv", "format_apt"]

FORMATS = ("csv", "apt", "gcode")
INCH = 25.4  # mm
_EXTENSIONS = {
    ".csv": "csv", ".txt": "csv", ".xyz": "csv", ".dat": "csv",
    ".apt": "apt", ".cl": "apt", ".cls": "apt", ".cldata": "apt", ".aptsource": "apt",
    ".nc": "gcode", ".ngc": "gcode", ".gcode": "gcode", ".g": "gcode", ".tap": "gcode", ".cnc": "gcode",
    ".mpf": "gcode",
}


@dataclass(frozen=True, eq=False)
class CLData:
    """CL points of one toolpath.

    Attributes
    ----------
    positions : ndarray, shape (M + 1, 3)
        Cutter-contact points (tool tips) in the workpiece frame, mm.
    tool_axes : ndarray, shape (M + 1, 3), or None
        Tool axis at every point (any non-zero length); None for 3-axis data.
    units : str
        Units of ``positions``: always 'mm' (files in inch are converted).
    source_id : str
        Where the data came from (a file path or a name).
    source_units : str
        The units the file declared ('mm' or 'inch').
    lines : ndarray of int, shape (M + 1,), or None
        The file line each point came from (1-based), for messages.
    """

    positions: np.ndarray
    tool_axes: np.ndarray | None = None
    units: str = "mm"
    source_id: str = ""
    source_units: str = "mm"
    lines: np.ndarray | None = field(default=None, repr=False)

    def __post_init__(self):
        where = self.source_id or "CL data"
        try:
            P = np.array(self.positions, dtype=float)
        except (TypeError, ValueError) as error:
            raise InputError(f"{where}: positions must be numbers: {error}") from None
        if P.ndim != 2 or P.shape[1] != 3:
            raise InputError(f"{where}: positions must have shape (M + 1, 3), got {P.shape}")
        if P.shape[0] == 0:
            raise InputError(f"{where}: no points")
        lines = None if self.lines is None else np.asarray(self.lines, dtype=int)
        if lines is not None and lines.shape != (P.shape[0],):
            raise InputError(f"{where}: lines must have one entry per point")

        def at(k):
            return f"point {k}" + (f" (line {lines[k]})" if lines is not None else "")

        bad = np.argwhere(~np.isfinite(P))
        if bad.size:
            k, j = bad[0]
            raise InputError(f"{where}: {at(k)}: coordinate {'xyz'[j]} = {float(P[k, j])!r} is not finite")
        O = None
        if self.tool_axes is not None:
            try:
                O = np.array(self.tool_axes, dtype=float)
            except (TypeError, ValueError) as error:
                raise InputError(f"{where}: tool axes must be numbers: {error}") from None
            if O.shape != P.shape:
                raise InputError(f"{where}: tool axes must have shape {P.shape} (one per point), got {O.shape}")
            bad = np.argwhere(~np.isfinite(O))
            if bad.size:
                k, j = bad[0]
                raise InputError(f"{where}: {at(k)}: tool axis component {'ijk'[j]} = {float(O[k, j])!r} is not finite")
            zero = np.flatnonzero(np.linalg.norm(O, axis=1) <= 1e-12)
            if zero.size:
                raise InputError(f"{where}: {at(zero[0])}: tool axis {O[zero[0]].tolist()} is zero")
            O.setflags(write=False)
        if self.units != "mm":
            raise InputError(f"{where}: CLData positions are in mm, got units {self.units!r}")
        if self.source_units not in ("mm", "inch"):
            raise InputError(f"{where}: source_units must be 'mm' or 'inch', got {self.source_units!r}")
        P.setflags(write=False)
        object.__setattr__(self, "positions", P)
        object.__setattr__(self, "tool_axes", O)
        if lines is not None:
            lines.setflags(write=False)
        object.__setattr__(self, "lines", lines)

    @property
    def n_points(self) -> int:
        return self.positions.shape[0]

    @property
    def has_orientation(self) -> bool:
        return self.tool_axes is not None

    def line_of(self, k: int) -> int | None:
        """The file line of point k, if known."""
        return None if self.lines is None else int(self.lines[k])


# -- format detection ---------------------------------------------------------------------------
def detect_format(path: str | Path, text: str | None = None) -> str:
    """'csv', 'apt' or 'gcode' from the file extension, else from the content."""
    ext = Path(path).suffix.lower()
    if ext in _EXTENSIONS:
        return _EXTENSIONS[ext]
    if text is not None:
        comment = ("#", "$$", "(", ";", "%")
        body = [ln.strip() for ln in text.splitlines() if ln.strip() and not ln.strip().startswith(comment)]
        head = " ".join(body[:50]).upper()
        if re.search(r"\bGOTO\s*/", head):
            return "apt"
        if re.search(r"(^|\s|\d)G0*[0-3](?![0-9.])", head) or re.search(r"G(20|21|90|91)(?![0-9.])", head):
            return "gcode"
        numeric = re.compile(r"[-+0-9.eE,;\s]+")
        if any(numeric.fullmatch(ln) for ln in body[:20]):
            return "csv"
    raise InputError(f"{path}: unknown CL format (extension {ext or 'none'!r}); give the format explicitly, "
                     f"one of {', '.join(FORMATS)}")


def read_cl(path: str | Path, format: str | None = None, *, units: str | None = None, machine=None) -> CLData:
    """Read a CL file; ``format`` None detects it (see :func:`detect_format`).

    ``units`` ('mm' or 'inch') overrides the CSV default; ``machine`` (a Machine or its name) is
    the kinematics for G-code A/C words (default 'five_axis_trt').
    """
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise InputError(f"CL file {str(path)!r} does not exist") from None
    except (OSError, UnicodeDecodeError) as error:
        raise InputError(f"cannot read CL file {str(path)!r}: {error}") from None
    fmt = format or detect_format(path, text)
    return parse_cl(text, fmt, source=str(path), units=units, machine=machine)


def parse_cl(text: str, format: str, *, source: str = "<string>", units: str | None = None, machine=None) -> CLData:
    """Parse CL text of a known ``format`` ('csv', 'apt' or 'gcode')."""
    if format == "csv":
        return parse_csv(text, source=source, units=units)
    if format == "apt":
        return parse_apt(text, source=source)
    if format == "gcode":
        return parse_gcode(text, source=source, machine=machine)
    raise InputError(f"{source}: unknown CL format {format!r}; supported: {', '.join(FORMATS)}")


def _units(value: str, where: str) -> str:
    v = value.strip().lower()
    if v in ("mm", "millimeter", "millimeters", "millimetre", "millimetres"):
        return "mm"
    if v in ("in", "inch", "inches"):
        return "inch"
    raise InputError(f"{where}: unknown units {value!r}; use mm or inch")


def _number(token: str, where: str) -> float:
    try:
        value = float(token)
    except ValueError:
        raise InputError(f"{where}: {token!r} is not a number") from None
    if not math.isfinite(value):
        raise InputError(f"{where}: {token!r} is not a finite number")
    return value


def _finish(points, axes, lines, source, source_units, need_axes_msg) -> CLData:
    if not points:
        raise InputError(f"{source}: no points found")
    P = np.array(points, dtype=float)
    O = None
    if any(a is not None for a in axes):
        missing = [i for i, a in enumerate(axes) if a is None]
        if missing:
            raise InputError(f"{source}:{lines[missing[0]]}: point {missing[0]} has no tool axis while others do "
                             f"({need_axes_msg})")
        O = np.array(axes, dtype=float)
    return CLData(positions=P, tool_axes=O, source_id=source, source_units=source_units, lines=np.array(lines))


# -- CSV ----------------------------------------------------------------------------------------
_SPLIT = re.compile(r"[,;\s]+")
_UNITS_COMMENT = re.compile(r"units?\s*[:=]\s*(\w+)", re.IGNORECASE)
_COLUMNS = ("x", "y", "z", "i", "j", "k")


def parse_csv(text: str, *, source: str = "<string>", units: str | None = None) -> CLData:
    """Points ``x y z [i j k]`` per line (see the module doc)."""
    declared = None
    order = None
    width = None
    points, axes, lines = [], [], []
    for number, raw in enumerate(text.splitlines(), start=1):
        where = f"{source}:{number}"
        line, _, comment = raw.partition("#")
        if comment:
            m = _UNITS_COMMENT.search(comment)
            if m:
                found = _units(m.group(1), where)
                if declared is not None and found != declared:
                    raise InputError(f"{where}: units changed from {declared} to {found}; one unit per file")
                declared = found
        line = line.strip()
        if not line:
            continue
        tokens = [t for t in _SPLIT.split(line) if t]
        if order is None and width is None and any(re.search(r"[a-df-zA-DF-Z]", t) for t in tokens):
            names = [t.lower() for t in tokens]
            if sorted(names) not in (sorted(_COLUMNS[:3]), sorted(_COLUMNS)) or len(set(names)) != len(names):
                raise InputError(f"{where}: header {line!r} must name the columns x, y, z [, i, j, k]")
            order = [names.index(c) for c in _COLUMNS[:len(names)]]
            width = len(names)
            continue
        if width is None:
            width = len(tokens)
            if width not in (3, 6):
                raise InputError(f"{where}: {width} values; a CSV CL line holds x y z or x y z i j k")
        if len(tokens) != width:
            raise InputError(f"{where}: {len(tokens)} values where the file has {width} per line")
        values = [_number(t, where) for t in tokens]
        if order is not None:
            values = [values[i] for i in order]
        points.append(values[:3])
        axes.append(values[3:] if width == 6 else None)
        lines.append(number)
    file_units = "mm"
    if units is not None:
        file_units = _units(units, source)
        if declared is not None and declared != file_units:
            raise InputError(f"{source}: the file declares units {declared} but {file_units} was requested")
    elif declared is not None:
        file_units = declared
    if file_units == "inch":
        points = [[INCH * c for c in p] for p in points]
    return _finish(points, axes, lines, source, file_units, "CSV lines must all have 3 or all 6 values")


def format_csv(cl: CLData, *, header: str | None = None) -> str:
    """CSV text of ``cl`` (exact floats; ``header`` goes in leading ``#`` comment lines)."""
    out = []
    if header:
        out += [f"# {line}" for line in header.splitlines()]
    out.append("# units: mm")
    if cl.tool_axes is None:
        out.append("x,y,z")
        out += [",".join(repr(float(v)) for v in p) for p in cl.positions]
    else:
        out.append("x,y,z,i,j,k")
        out += [",".join(repr(float(v)) for v in np.concatenate([p, o])) for p, o in zip(cl.positions, cl.tool_axes)]
    return "\n".join(out) + "\n"


# -- APT / CLDATA -------------------------------------------------------------------------------
_APT_SKIP = frozenset({
    "PARTNO", "PPRINT", "INSERT", "MACHIN", "CUTTER", "LOADTL", "TOOLNO", "TURRET", "SELECT", "FEDRAT",
    "SPINDL", "COOLNT", "RAPID", "MULTAX", "END", "FINI", "STOP", "OPSTOP", "FROM", "CLRSRF", "DISPLY",
    "NOPOST", "OPSKIP", "DELAY", "AUXFUN", "PREFUN", "SEQNO", "TITLES", "REMARK", "DRAFT", "CUTCOM",
    "CLDATA", "CAMERA", "PITCH", "MODE", "SET", "TLON", "TLOFF", "SAFPOS", "HEAD", "OPERATION",
})


def _apt_statements(text: str, source: str):
    """(first line, statement) with $$ comments removed and $ continuations joined."""
    pending, first = "", None
    for number, raw in enumerate(text.splitlines(), start=1):
        line = raw.split("$$", 1)[0].rstrip()
        if not line.strip() and not pending:
            continue
        if first is None:
            first = number
        if line.endswith("$"):
            pending += line[:-1]
            continue
        yield first, (pending + line).strip()
        pending, first = "", None
    if pending.strip():
        raise InputError(f"{source}:{first}: statement continued with '$' past the end of the file")


def parse_apt(text: str, *, source: str = "<string>") -> CLData:
    """GOTO points of an APT / CLDATA file (see the module doc)."""
    scale, file_units, seen_units = 1.0, "mm", False
    axis = None
    points, axes, lines = [], [], []
    for number, statement in _apt_statements(text, source):
        where = f"{source}:{number}"
        if not statement:
            continue
        major, slash, rest = statement.partition("/")
        major = major.strip().upper()
        if not re.fullmatch(r"[A-Z][A-Z0-9_]*", major):
            raise InputError(f"{where}: cannot read statement {statement!r}")
        if major == "GOTO":
            values = [_number(t.strip(), where) for t in rest.split(",") if t.strip()]
            if len(values) not in (3, 6):
                raise InputError(f"{where}: GOTO takes x,y,z or x,y,z,i,j,k, got {len(values)} value(s)")
            points.append([scale * v for v in values[:3]])
            axes.append(values[3:] if len(values) == 6 else axis)
            lines.append(number)
        elif major == "UNITS":
            found = _units(rest, where)
            if seen_units and found != file_units and points:
                raise InputError(f"{where}: units change from {file_units} to {found} after points; one unit per file")
            file_units, scale, seen_units = found, (INCH if found == "inch" else 1.0), True
        elif major == "TLAXIS":
            values = [_number(t.strip(), where) for t in rest.split(",") if t.strip()]
            if len(values) != 3:
                raise InputError(f"{where}: TLAXIS takes i,j,k, got {len(values)} value(s)")
            axis = values
        elif major in _APT_SKIP:
            continue
        else:
            raise InputError(f"{where}: unsupported statement {major}{slash}...; the fitter reads GOTO points "
                             f"(with UNITS, TLAXIS and non-motion statements)")
    return _finish(points, axes, lines, source, file_units, "give every GOTO six values or set TLAXIS first")


def format_apt(cl: CLData, *, partno: str = "NURBS_CNC") -> str:
    """APT CLDATA text of ``cl`` (GOTO statements, exact floats)."""
    out = [f"PARTNO/{partno}", "UNITS/MM"]
    if cl.tool_axes is not None:
        out.append("MULTAX/ON")
        out += ["GOTO/" + ",".join(repr(float(v)) for v in np.concatenate([p, o]))
                for p, o in zip(cl.positions, cl.tool_axes)]
    else:
        out += ["GOTO/" + ",".join(repr(float(v)) for v in p) for p in cl.positions]
    out.append("FINI")
    return "\n".join(out) + "\n"


# -- G-code -------------------------------------------------------------------------------------
_WORD = re.compile(r"([A-Z])\s*([-+]?(?:\d+\.?\d*|\.\d+)(?:E[-+]?\d+)?)")
_G_IGNORED = {17, 18, 19, 40, 49, 54, 55, 56, 57, 58, 59, 61, 64, 80, 94, 17.1, 43, 43.4, 54.1, 15, 16, 69}
_IGNORED_WORDS = set("NFSTMHDPQLOR")


def _strip_gcode_comments(line: str, where: str) -> str:
    out, depth = [], 0
    for ch in line:
        if ch == "(":
            depth += 1
        elif ch == ")":
            if depth == 0:
                raise InputError(f"{where}: ')' without '('")
            depth -= 1
        elif ch == ";" and depth == 0:
            break
        elif depth == 0:
            out.append(ch)
    if depth:
        raise InputError(f"{where}: '(' comment not closed on this line")
    return "".join(out)


def parse_gcode(text: str, *, source: str = "<string>", machine=None) -> CLData:
    """Linear moves of a G-code program (see the module doc)."""
    scale, file_units, units_set = 1.0, "mm", False
    absolute = True
    motion = None
    pos = {c: 0.0 for c in "XYZAC"}
    axis = None
    kind = None  # 'ijk' or 'ac' once a tool-axis word appears
    rows, axes, lines = [], [], []
    for number, raw in enumerate(text.splitlines(), start=1):
        where = f"{source}:{number}"
        line = _strip_gcode_comments(raw, where).strip().upper()
        if line.startswith("/"):
            line = line[1:].strip()
        if not line or line == "%":
            continue
        words = []
        cursor = 0
        for m in _WORD.finditer(line):
            if line[cursor:m.start()].strip():
                raise InputError(f"{where}: cannot read {line[cursor:m.start()].strip()!r} in {raw.strip()!r}")
            words.append((m.group(1), m.group(2)))
            cursor = m.end()
        if line[cursor:].strip():
            raise InputError(f"{where}: cannot read {line[cursor:].strip()!r} in {raw.strip()!r}")
        coords, tool = {}, {}
        for letter, value in words:
            if letter == "G":
                code = float(value)
                code = int(code) if code.is_integer() else code
                if code in (0, 1):
                    motion = code
                elif code in (20, 21):
                    new_units = "inch" if code == 20 else "mm"
                    if units_set and new_units != file_units and rows:
                        raise InputError(f"{where}: units change from {file_units} to {new_units} after moves; "
                                         f"one unit per file")
                    file_units, scale, units_set = new_units, (INCH if code == 20 else 1.0), True
                elif code in (90, 91):
                    absolute = code == 90
                elif code in (2, 3):
                    raise InputError(f"{where}: G0{code} circular moves are not supported; the fitter reads G00/G01 "
                                     f"linear moves")
                elif code in _G_IGNORED:
                    continue
                else:
                    raise InputError(f"{where}: G{value} is not supported (linear moves G00/G01, G20/G21, G90/G91)")
            elif letter in "XYZ":
                if letter in coords:
                    raise InputError(f"{where}: {letter} given twice")
                coords[letter] = _number(value, where)
            elif letter in "AC":
                if letter in coords:
                    raise InputError(f"{where}: {letter} given twice")
                coords[letter] = _number(value, where)
            elif letter in "IJK":
                if letter in tool:
                    raise InputError(f"{where}: {letter} given twice")
                tool[letter] = _number(value, where)
            elif letter == "B":
                raise InputError(f"{where}: B rotary words are not supported; the 5-axis machine has A and C")
            elif letter in _IGNORED_WORDS:
                continue
            else:
                raise InputError(f"{where}: word {letter}{value} is not supported")
        rotary = {c for c in coords if c in "AC"}
        if tool and rotary:
            raise InputError(f"{where}: both I J K and A C given; use one form of tool axis")
        if tool or rotary:
            this = "ijk" if tool else "ac"
            if kind is not None and kind != this:
                raise InputError(f"{where}: {'I J K' if tool else 'A C'} words after "
                                 f"{'A C' if kind == 'ac' else 'I J K'} "
                                 f"ones; a program uses one form of tool axis")
            kind = this
        if tool:
            if set(tool) != set("IJK"):
                raise InputError(f"{where}: a tool axis needs all of I, J and K, got {''.join(sorted(tool))}")
            axis = [tool["I"], tool["J"], tool["K"]]
        if not coords and not tool:
            continue
        if motion is None:
            raise InputError(f"{where}: coordinates before any G00/G01 motion mode")
        for letter, value in coords.items():
            value = value * scale if letter in "XYZ" else value
            pos[letter] = value if absolute else pos[letter] + value
        rows.append([pos[c] for c in "XYZAC"])
        axes.append(axis)
        lines.append(number)
    if not rows:
        raise InputError(f"{source}: no G00/G01 moves found")
    Q = np.array(rows, dtype=float)
    if kind == "ac":
        from nurbs_cnc.core.kinematics import kinematics_for

        kin = kinematics_for(machine if machine is not None else "five_axis_trt")
        if kin.kinematics != "table_tilting_ac":
            raise InputError(f"{source}: A/C words need a table-tilting A/C machine, "
                             f"machine {kin.machine.name!r} is {kin.kinematics}")
        machine_axes = np.column_stack([Q[:, :3], np.radians(Q[:, 3]), np.radians(Q[:, 4])])
        pose = kin.forward(machine_axes)
        return CLData(positions=pose.C, tool_axes=pose.O, source_id=source, source_units=file_units,
                      lines=np.array(lines))
    return _finish(Q[:, :3].tolist(), axes, lines, source, file_units, "set I J K on the first move")
