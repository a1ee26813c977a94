"""Write the CL corpus of the fitter's tests (test/core/fitting/test_corpus.py) and benchmark.

    .venv/bin/python test/data/cl/make_corpus.py        # rewrites test/data/cl/*.{cls,apt,aptsource,csv}

Each file is a cut whose geometry is known in closed form (a curve on an analytic surface, lines
and arcs, a tool axis from the surface normal with a lead angle), sampled the way a CAM system
does it - by chordal deviation (intol) and a maximum step, straight moves as their two end points -
and written the way CAM systems and their post inputs write it: NX CLSF (TOOL PATH/, TLDATA/,
MSYS/, PAINT/, FEDRAT/MMPM, RAPID, GOTO with 4 / 7 decimals, END-OF-PATH), CATIA APT ($$ header,
PARTNO with a space, MULTAX, CUTTER/ and TOOLNO/ with $ continuations, GOTO  / with 5 / 6
decimals), a Fusion-style APT (PPRINT/'...', UNITS/..., MULTAX/ON, MCS/ with $), a generic APT in
inches, and CAM point exports as CSV. Deterministic: no random numbers, so the files and the
test figures never change unless this script does.

``CASES`` describes each file for the tests: its kind, whether it is closed, and whether the fit
is expected to fail (a genuine sharp corner, until a program reader segments at corners).
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
INCH = 25.4


@dataclass(frozen=True)
class Case:
    name: str
    kind: str
    closed: bool = False
    expect: str = "converged"


CASES = (
    Case("nx_dense_raster_finish.cls", "3-axis ball-nose raster finish, looped stepovers, dense (NX CLSF)"),
    Case("cam_sparse_flowline.csv", "3-axis finishing pass, sparse (CAM point export, CSV)"),
    Case("catia_flowline_5axis.aptsource", "5-axis flow line on a saddle, axis = normal + 5 deg lead (CATIA APT)"),
    Case("nx_chamfer_contour_5axis.cls", "5-axis chamfer of a rounded rectangle, closed, axis turning (NX CLSF)",
         closed=True),
    Case("fusion_tilted_face_5axis.apt", "5-axis finish of a tilted face, nearly constant axis (Fusion-style APT)"),
    Case("inch_cam_profile.apt", "2.5D cam-lobe profile, closed, inch units (APT, UNITS/INCHES)", closed=True),
    Case("plunge_and_lines.apt", "plunge, arc lead-in, long straight lines, turnaround, retract (APT)"),
    Case("engraving_20mm.csv", "20 mm closed engraving contour, 50 points (CSV)", closed=True),
    Case("blade_sweep_1m_5axis.cls", "1 m 5-axis sweep with 3- and 6-value GOTOs (NX CLSF)"),
    Case("impeller_flank_5axis.csv", "impeller blade flank, strongly turning axis (CSV x,y,z,i,j,k)"),
    Case("sharp_corner_pocket.apt", "square pocket wall with G1 corners (APT)", closed=True, expect="corner"),
)


# -- sampling as CAM does it ----------------------------------------------------------------------
def chordal(points: np.ndarray, intol: float, max_step: float, axes: np.ndarray | None = None,
            max_turn: float = np.inf) -> np.ndarray:
    """Indices into a dense polyline ``points`` (a curve sampled finely) of the CL points a CAM
    system would output: each chord as long as its deviation from the curve stays <= intol, its
    length <= max_step and (with ``axes``) the tool axis turns by no more than ``max_turn`` rad."""
    keep = [0]
    i = 0
    n = points.shape[0]
    along = np.concatenate(([0.0], np.cumsum(np.linalg.norm(np.diff(points, axis=0), axis=1))))
    while i < n - 1:
        lo, hi = i + 1, min(n - 1, int(np.searchsorted(along, along[i] + max_step, side="right")))
        best = lo
        while lo <= hi:  # bisection on the chord end: deviation grows with the chord (convex pieces)
            j = (lo + hi) // 2
            a, b = points[i], points[j]
            ab = b - a
            L = np.linalg.norm(ab)
            mid = points[i + 1:j]
            if mid.size:
                t = np.clip((mid - a) @ ab / max(L * L, 1e-300), 0, 1)
                dev = np.linalg.norm(mid - a - t[:, None] * ab, axis=1).max()
            else:
                dev = 0.0
            turn = 0.0 if axes is None else np.arccos(np.clip(axes[i] @ axes[j], -1, 1))
            if dev <= intol and L <= max_step and turn <= max_turn:
                best, lo = j, j + 1
            else:
                hi = j - 1
        keep.append(best)
        i = best
    return np.array(keep)


def dense(curve, t0: float, t1: float, n: int = 200_001):
    t = np.linspace(t0, t1, n)
    return t, curve(t)


def unit(v):
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


def lead(normal, tangent, degrees):
    """The normal tilted by a lead angle towards the feed direction."""
    a = np.radians(degrees)
    return unit(np.cos(a) * normal + np.sin(a) * unit(tangent - np.sum(tangent * normal, axis=1)[:, None] * normal))


# -- writers --------------------------------------------------------------------------------------
def nx_clsf(name, tool, points, axes=None, *, feed=1200.0, three_value=None):
    """NX CLSF: TOOL PATH/, TLDATA/, MSYS/, PAINT/, RAPID, FEDRAT/MMPM, GOTO/x,y,z[,i,j,k], END-OF-PATH."""
    out = [f"TOOL PATH/{name},TOOL,{tool}", "TLDATA/MILL,10.0000,5.0000,75.0000,0.0000,0.0000",
           "MSYS/0.0000,0.0000,0.0000,1.0000000,0.0000000,0.0000000,0.0000000,1.0000000,0.0000000",
           "$$ centerline data", "PAINT/PATH", "PAINT/SPEED,10", "PAINT/COLOR,186", "RAPID"]
    first = True
    for k, p in enumerate(points):
        xyz = ",".join(f"{v:.4f}" for v in p)
        if axes is None or (three_value is not None and three_value[k]):  # keeps the last axis
            out.append(f"GOTO/{xyz}")
        else:
            out.append(f"GOTO/{xyz}," + ",".join(f"{v:.7f}" for v in axes[k]))
        if first:
            out += ["PAINT/COLOR,42", f"FEDRAT/MMPM,{feed:.4f}", "PAINT/COLOR,31"]
            first = False
    out += ["PAINT/SPEED,10", "PAINT/TOOL,NOMORE", "END-OF-PATH", ""]
    return "\n".join(out)


def catia_apt(part, operation, points, axes):
    out = ["$$ -----------------------------------------------------------------",
           "$$     Generated on Thursday, March 14, 2024 10:12:41 AM",
           "$$     CATIA APT VERSION 1.0",
           "$$ -----------------------------------------------------------------",
           "$$ Manufacturing Program.1", "$$ Part Operation.1", "$$*CATIA0", "$$ Manufacturing Program.1",
           "$$     1.00000     0.00000     0.00000     0.00000",
           "$$     0.00000     1.00000     0.00000     0.00000",
           "$$     0.00000     0.00000     1.00000     0.00000",
           f"PARTNO {part}",
           "$$ OPERATION NAME : Tool Change.1", "$$  Start generation of : Tool Change.1", "MULTAX",
           "$$ TOOLCHANGEBEGINNING",
           "CUTTER/ 10.000000,  5.000000,  0.000000,  5.000000,  0.000000,$",
           "         0.000000, 50.000000",
           "TOOLNO/1,MILL,1,0,   10.000000,  100.000000,$",
           "  50.000000,  100.000000,   10.000000,    5.000000,,   50.000000,$",
           " 1000.000000,MMPM,   8000.000000,RPM,CLW,$", "ON,,NOTE",
           "TPRINT/T1 Ball Mill D 10,T1 Ball Mill D 10,T1 Ball Mill D 10", "LOADTL/1,1,1", "$$ TOOLCHANGEEND",
           "$$  End of generation of : Tool Change.1",
           f"$$ OPERATION NAME : {operation}", f"$$  Start generation of : {operation}",
           "LOADTL/1,1", "SPINDL/ 8000.0000,RPM,CLW", "FEDRAT/ 1500.0000,MMPM", "INTOL/ 0.0100", "OUTTOL/ 0.0100"]
    for p, a in zip(points, axes):
        out.append("GOTO  / " + ", ".join(f"{v:10.5f}" for v in p) + ", " + ", ".join(f"{v:9.6f}" for v in a))
    out += [f"$$  End of generation of : {operation}", "SPINDL/OFF", "END", ""]
    return "\n".join(out)


def fusion_apt(comment, points, axes):
    out = ["PARTNO/'TILTED_FACE'", "PPRINT/'NEW SECTION'", "PPRINT/'Strategy: multiAxisContour'",
           f"PPRINT/'Comment: {comment}'", "UNITS/MM", "MULTAX/ON", "PPRINT/'MATRIX DEFINITION'",
           "MCS/1, 0, 0, $", "0, 1, 0, $", "0, 0, 1, $", "0, 0, 0",
           "CUTTER/6, 3, 0, 0, 0, 0, 40", "LOADTL/2", "SPINDL/12000, RPM, CLW", "COOLNT/ON",
           "FEDRAT/2000, MMPM"]
    out += ["GOTO/" + ", ".join(f"{v:.4f}" for v in p) + ", " + ", ".join(f"{v:.6f}" for v in a)
            for p, a in zip(points, axes)]
    out += ["COOLNT/OFF", "SPINDL/OFF", "END", "FINI", ""]
    return "\n".join(out)


def generic_apt(part, points, *, units="MM", digits=4, feeds=None, header=()):
    """APT with 3-value GOTOs; ``feeds``: {index: statement before that GOTO} (RAPID, FEDRAT/...)."""
    out = [f"PARTNO/{part}", f"UNITS/{units}", *header, "CUTTER/0.2500" if units == "INCHES" else "CUTTER/6.0",
           "SPINDL/6000,CLW"]
    for k, p in enumerate(points):
        if feeds and k in feeds:
            out.append(feeds[k])
        out.append("GOTO/" + ",".join(f"{v:.{digits}f}" for v in p))
    out += ["FINI", ""]
    return "\n".join(out)


def csv(points, axes=None, header=None, comment=None):
    out = [] if comment is None else [f"# {line}" for line in comment.splitlines()]
    if axes is None:
        out.append(header or "X,Y,Z")
        out += [",".join(f"{v:.5f}" for v in p) for p in points]
    else:
        out.append(header or "x,y,z,i,j,k")
        out += [",".join(f"{v:.5f}" for v in p) + "," + ",".join(f"{v:.7f}" for v in a) for p, a in zip(points, axes)]
    return "\n".join(out) + "\n"


# -- the cuts -------------------------------------------------------------------------------------
def raster_finish():
    """Ball-nose raster over z = 10 + 4 sin(x/15) cos(y/20), 150 x 60 mm, stepover 0.5 mm, looped
    (semicircular) stepovers; CAM intol 0.002 mm, step <= 0.375 mm: about 50 000 points."""
    def height(x, y):
        return 10 + 4 * np.sin(x / 15) * np.cos(y / 20)

    step, n_pass, length = 0.5, 120, 150.0
    pieces = []
    for k in range(n_pass):
        y = k * step
        x = np.linspace(0, length, 20001) if k % 2 == 0 else np.linspace(length, 0, 20001)
        pieces.append(np.column_stack([x, np.full_like(x, y), height(x, np.full_like(x, y))]))
        if k < n_pass - 1:  # the loop to the next pass: a half circle of radius step / 2 beyond the edge
            th = np.linspace(0, np.pi, 401)[1:-1]
            cx = length if k % 2 == 0 else 0.0
            side = 1 if k % 2 == 0 else -1
            xs = cx + side * 0.5 * step * np.sin(th)
            ys = y + 0.5 * step * (1 - np.cos(th))
            pieces.append(np.column_stack([xs, ys, height(np.full_like(xs, cx), ys)]))
    path = np.vstack(pieces)
    return path[chordal(path, 0.002, 0.375)]


def sparse_flowline():
    t, C = dense(lambda t: np.column_stack([t, 15 * np.sin(t / 25), 5 + 3 * np.cos(t / 18)]), 0, 120)
    return C[chordal(C, 0.05, 8.0)]


def catia_flowline():
    def surface(x, y):
        return (x * x - y * y) / 200.0

    def normal(x, y):
        return unit(np.column_stack([-x / 100.0, y / 100.0, np.ones_like(x)]))

    t = np.linspace(-60, 60, 200001)
    y = 20 * np.sin(t / 40)
    C = np.column_stack([t, y, surface(t, y)])
    n = normal(t, y)
    tangent = np.gradient(C, axis=0)
    axes = lead(n, tangent, 5.0)
    keep = chordal(C, 0.01, 1.0)
    return C[keep], axes[keep]


def chamfer_contour():
    """Rounded rectangle 80 x 50 mm, corner radius 8, at z = -2; the tool leans 45 deg outwards
    along the contour's normal, smoothed (CAM's smooth-axis option) so that it starts turning 10 mm
    before each corner. CL points: intol 0.005 mm and a new point whenever the axis has turned 0.5 deg."""
    W, H, R = 80.0, 50.0, 8.0
    side_x, side_y, arc = H - 2 * R, W - 2 * R, 0.5 * np.pi * R
    pieces = [("line", side_x / 2), ("arc", arc), ("line", side_y), ("arc", arc), ("line", side_x), ("arc", arc),
              ("line", side_y), ("arc", arc), ("line", side_x / 2)]
    total = sum(length for _, length in pieces)
    s = np.linspace(0, total, 400001)
    # Heading of the contour (counter-clockwise from the middle of the right side): it turns by
    # 90 deg on every arc; the tool's lean direction follows it, Gaussian-smoothed over 10 mm.
    heading = np.full_like(s, 0.5 * np.pi)
    start = 0.0
    for kind, length in pieces:
        if kind == "arc":
            heading += 0.5 * np.pi * np.clip((s - start) / length, 0, 1)
        start += length
    ds = s[1] - s[0]
    xy = np.column_stack([np.cumsum(np.cos(heading)) * ds, np.cumsum(np.sin(heading)) * ds])
    xy += np.array([W / 2, 0.0]) - xy[0]
    reach = int(10.0 / ds)                                              # +-3 sigma = +-10 mm
    kernel = np.exp(-0.5 * (np.arange(-reach, reach + 1) * ds / 3.3) ** 2)
    padded = np.concatenate([heading[-reach - 1:-1] - 2 * np.pi, heading, heading[1:reach + 1] + 2 * np.pi])
    smooth = np.convolve(padded, kernel / kernel.sum(), mode="same")[reach:-reach]
    normal = np.column_stack([np.sin(smooth), -np.cos(smooth)])          # outwards (right of the heading)
    C = np.column_stack([xy, np.full(s.size, -2.0)])
    O = unit(np.column_stack([np.sin(np.pi / 4) * normal, np.full(s.size, np.cos(np.pi / 4))]))
    keep = chordal(C, 0.005, 20.0, O, np.radians(0.5))
    P, A = C[keep], O[keep]
    P[-1], A[-1] = P[0], A[0]
    return P, A


def tilted_face():
    """A wavy pass on a face tilted 15 deg about x; the axis is the face normal with a lead that
    varies by +-0.3 deg (nearly constant)."""
    tilt = np.radians(15)
    t = np.linspace(0, 1, 200001)
    u = 300 * t
    v = 25 * np.sin(2 * np.pi * t * 1.5) + 8 * np.sin(2 * np.pi * t * 4)
    C = np.column_stack([u, v * np.cos(tilt), 20 + v * np.sin(tilt)])
    n = np.tile([0.0, -np.sin(tilt), np.cos(tilt)], (t.size, 1))
    tangent = np.gradient(C, axis=0)
    a = np.radians(2.0 + 0.3 * np.sin(2 * np.pi * t))[:, None]
    tdir = unit(tangent - np.sum(tangent * n, axis=1)[:, None] * n)
    axes = unit(np.cos(a) * n + np.sin(a) * tdir)
    keep = chordal(C, 0.005, 0.2)
    return C[keep], axes[keep]


def cam_profile_inch():
    """A closed cam lobe r = 1.5 + 0.45 (1 - cos th)^2 / 4 inch, at z = -0.25 in, intol 0.0002 in."""
    th = np.linspace(0, 2 * np.pi, 200001)
    r = 1.5 + 0.45 * (1 - np.cos(th)) ** 2 / 4
    C = np.column_stack([r * np.cos(th), r * np.sin(th), np.full_like(th, -0.25)])
    keep = chordal(C, 0.0002, 0.08)
    P = C[keep]
    P[-1] = P[0]
    return P


def plunge_and_lines():
    """Rapid above, plunge 25 mm, a quarter-arc lead-in (R 5, XZ), a 180 mm line, a 180 deg turn (R 10,
    XY), the line back, a quarter-arc lead-out and the retract; lines as their end points."""
    phi = np.linspace(0, 0.5 * np.pi, 2001)
    lead_in = np.column_stack([5 - 5 * np.cos(phi), np.zeros_like(phi), 5 - 5 * np.sin(phi)])      # down, then +x
    th = np.linspace(-0.5 * np.pi, 0.5 * np.pi, 4001)
    turn = np.column_stack([185 + 10 * np.cos(th), 10 + 10 * np.sin(th), np.zeros_like(th)])
    lead_out = np.column_stack([5 - 5 * np.sin(phi), np.full_like(phi, 20.0), 5 - 5 * np.cos(phi)])  # -x, then up
    pieces = [np.array([[0.0, 0.0, 30.0]])]
    for arc in (lead_in, turn, lead_out):                    # each arc's chords; the lines between them
        pieces.append(arc[chordal(arc, 0.005, 2.0)])
    pieces.append(np.array([[0.0, 20.0, 30.0]]))
    return np.vstack(pieces)


def engraving():
    """A closed trefoil blob r = 8 + 1.5 cos(3 th) mm: 20 mm across, 50 points (49 + the closing one)."""
    th = np.linspace(0, 2 * np.pi, 50)
    r = 8 + 1.5 * np.cos(3 * th)
    P = np.column_stack([r * np.cos(th), r * np.sin(th), np.full_like(th, -0.1)])
    P[-1] = P[0]
    return P


def blade_sweep():
    """1 m sweep: y = 40 sin(x/300) + 5 sin(x/70), z = 60 (x/1000)^2 + 3 cos(x/90); the axis turns
    smoothly by ~40 deg along it; intol 0.005, step <= 0.2 mm (~5000 points)."""
    x = np.linspace(0, 1000, 400001)
    C = np.column_stack([x, 40 * np.sin(x / 300) + 5 * np.sin(x / 70), 60 * (x / 1000) ** 2 + 3 * np.cos(x / 90)])
    s = x / 1000
    axes = unit(np.column_stack([0.5 * s, -0.3 + 0.6 * s * s, 0.95 - 0.15 * s]))
    keep = chordal(C, 0.005, 0.2)
    return C[keep], axes[keep]


def impeller_flank():
    """A flank line on a blade: r = 40 + 25 t, theta = 1.2 t, z = 30 t (t in [0, 1]); the axis runs
    along the blade span and turns by ~60 deg; intol 0.005, step <= 0.25 mm."""
    t = np.linspace(0, 1, 200001)
    r, th, z = 40 + 25 * t, 1.2 * t, 30 * t
    C = np.column_stack([r * np.cos(th), r * np.sin(th), z])
    span = np.column_stack([np.cos(th + 0.6 * t), np.sin(th + 0.6 * t), 0.4 + 0.8 * t])
    axes = unit(span)
    keep = chordal(C, 0.005, 0.25)
    return C[keep], axes[keep]


def sharp_pocket():
    """A 40 x 40 mm square pocket wall at z = -5 with sharp G1 corners (each side a few chords)."""
    corners = np.array([[0, 0], [40, 0], [40, 40], [0, 40], [0, 0]], dtype=float)
    pts = [corners[0]]
    for a, b in zip(corners[:-1], corners[1:]):
        for f in np.linspace(0, 1, 5)[1:]:
            pts.append(a + f * (b - a))
    P = np.array(pts)
    return np.column_stack([P, np.full(len(P), -5.0)])


def held_axis(O: np.ndarray, step: float) -> np.ndarray:
    """Which GOTOs a post writes with three values: it repeats the tool axis only when it has turned
    by more than ``step`` rad since the last one written (the reader keeps the last one, as APT)."""
    flags = np.zeros(O.shape[0], dtype=bool)
    last = O[0]
    for k in range(1, O.shape[0]):
        if np.arccos(np.clip(O[k] @ last, -1, 1)) <= step:
            flags[k] = True
        else:
            last = O[k]
    return flags


def main() -> None:
    files = {}
    files["nx_dense_raster_finish.cls"] = nx_clsf("RASTER_FINISH", "BALL_D6", raster_finish(), feed=3000.0)
    files["cam_sparse_flowline.csv"] = csv(sparse_flowline(), header="X,Y,Z")
    P, O = catia_flowline()
    files["catia_flowline_5axis.aptsource"] = catia_apt("SADDLE_DEMO", "Multi-Axis Flank Contouring.1", P, O)
    P, O = chamfer_contour()
    files["nx_chamfer_contour_5axis.cls"] = nx_clsf("CHAMFER_5AX", "CHAMFER_D12", P, O, feed=800.0)
    P, O = tilted_face()
    files["fusion_tilted_face_5axis.apt"] = fusion_apt("tilted face finish, 2 deg lead", P, O)
    files["inch_cam_profile.apt"] = generic_apt("CAM_LOBE", cam_profile_inch(), units="INCHES", digits=5,
                                                header=("PPRINT/CAM LOBE PROFILE, INCH",))
    plunge = plunge_and_lines()
    files["plunge_and_lines.apt"] = generic_apt("SLOT", plunge, feeds={0: "RAPID", 1: "FEDRAT/300,MMPM",
                                                                        3: "FEDRAT/1200,MMPM"})
    files["engraving_20mm.csv"] = csv(engraving(), header="x,y,z", comment="engraving contour\nunits: mm")
    P, O = blade_sweep()
    files["blade_sweep_1m_5axis.cls"] = nx_clsf("BLADE_SWEEP", "BALL_D20", P, O, three_value=held_axis(O, 2e-4))
    P, O = impeller_flank()
    files["impeller_flank_5axis.csv"] = csv(P, O, comment="impeller flank, tool axis along the blade span")
    files["sharp_corner_pocket.apt"] = generic_apt("POCKET", sharp_pocket())
    for name, text in files.items():
        (HERE / name).write_text(text)
        print(f"wrote {name}: {text.count('GOTO') or text.count(chr(10)) - 1} points")


if __name__ == "__main__":
    main()
