"""The double-spline toolpath: tool tip C(u) and a second point on the tool axis C_up(u) (Sec. 3.3).

Both splines share the knot vector and degree, so one parameter u gives the cutter-contact point
and the tool orientation together (Eq. 3.29-3.30). A 3-axis (or X-Y) toolpath has no upper spline.

Orientation derivatives (Eq. 4.51, re-derived). With the tool axis a = TA(u) and its length
r = |a|, a = r O. Differentiating r^2 = a.a and a = r O repeatedly:

    r'   = (a.a') / r
    r''  = (a'.a' + a.a'' - r'^2) / r
    r''' = (3 a'.a'' + a.a''' - 3 r' r'') / r
    O'   = (a'   - r' O) / r
    O''  = (a''  - 2 r' O' - r'' O) / r
    O''' = (a''' - 3 r' O'' - 3 r'' O' - r''' O) / r

(the same quotient rule as Eq. 3.14-3.16 with w replaced by r). Expanded, O'' reads
a''/r - (a r'' + 2 a' r')/r^2 + 2 a r'^2/r^3: the printed Eq. 4.51 has the sign of its
2 TA_u |TA|_u term flipped.
"""
from __future__ import annotations

import numpy as np

from nurbs_cnc.core.errors import InputError
from nurbs_cnc.core.geometry.nurbs import NurbsCurve

__all__ = ["DoubleSpline"]

# |TA| below this fraction of the toolpath's size is treated as a degenerate tool axis.
DEGENERATE_AXIS = 1e-12


class DoubleSpline:
    """Tool tip and tool-axis splines of one toolpath (Eq. 3.29).

    Parameters
    ----------
    tool_tip : NurbsCurve
        C(u), 2-D or 3-D, mm.
    tool_axis_top : NurbsCurve or None
        C_up(u), 3-D, same knots and degree as ``tool_tip`` (weights may differ). None for
        3-axis / X-Y toolpaths.
    """

    __slots__ = ("_tip", "_top", "_frozen")

    def __init__(self, tool_tip: NurbsCurve, tool_axis_top: NurbsCurve | None = None):
        if not isinstance(tool_tip, NurbsCurve):
            raise InputError(f"tool_tip must be a NurbsCurve, got {type(tool_tip).__name__}")
        if tool_tip.dimension not in (2, 3):
            raise InputError(f"tool_tip must be 2-D or 3-D, got {tool_tip.dimension}-D")
        if tool_axis_top is not None:
            if not isinstance(tool_axis_top, NurbsCurve):
                raise InputError(f"tool_axis_top must be a NurbsCurve or None, got {type(tool_axis_top).__name__}")
            if tool_tip.dimension != 3 or tool_axis_top.dimension != 3:
                raise InputError(
                    f"a 5-axis toolpath needs 3-D splines; tool_tip is {tool_tip.dimension}-D, "
                    f"tool_axis_top is {tool_axis_top.dimension}-D")
            if tool_axis_top.degree != tool_tip.degree:
                raise InputError(
                    f"tool_axis_top has degree {tool_axis_top.degree}, tool_tip degree {tool_tip.degree}; "
                    f"the splines must share degree and knots")
            if tool_axis_top.knots.shape != tool_tip.knots.shape or np.any(tool_axis_top.knots != tool_tip.knots):
                if tool_axis_top.knots.shape != tool_tip.knots.shape:
                    detail = f"{tool_axis_top.knots.size} knots vs {tool_tip.knots.size}"
                else:
                    i = int(np.flatnonzero(tool_axis_top.knots != tool_tip.knots)[0])
                    detail = (f"knots[{i}] = {float(tool_axis_top.knots[i])!r} vs "
                              f"{float(tool_tip.knots[i])!r}")
                raise InputError(f"tool_axis_top and tool_tip must share the knot vector: {detail}")
        self._tip = tool_tip
        self._top = tool_axis_top
        self._frozen = True

    def __setattr__(self, name, value):
        if getattr(self, "_frozen", False):
            raise AttributeError(f"DoubleSpline is immutable; cannot set {name!r}")
        object.__setattr__(self, name, value)

    def __repr__(self) -> str:
        kind = "5-axis" if self._top is not None else f"{self._tip.dimension}-D tool tip only"
        return f"DoubleSpline({kind}, degree={self.degree}, control_points={self._tip.n_control_points})"

    @property
    def tool_tip(self) -> NurbsCurve:
        return self._tip

    @property
    def tool_axis_top(self) -> NurbsCurve | None:
        return self._top

    @property
    def has_orientation(self) -> bool:
        return self._top is not None

    @property
    def degree(self) -> int:
        return self._tip.degree

    @property
    def knots(self) -> np.ndarray:
        return self._tip.knots

    @property
    def domain(self) -> tuple[float, float]:
        return self._tip.domain

    def position(self, u, nu: int = 0) -> np.ndarray:
        """C^(nu)(u), tool-tip position or its derivative; (N, d) or (d,) for scalar u."""
        return self._tip(u, nu)

    def _require_axis(self):
        if self._top is None:
            raise InputError("this toolpath has no tool_axis_top spline (3-axis): no tool axis or orientation")

    def tool_axis(self, u, order: int = 0) -> np.ndarray:
        """TA(u) = C_up(u) - C(u) and its derivatives (Eq. 3.30, 4.50).

        Returns shape (order + 1, N, 3) ((order + 1, 3) for scalar u), mm per unit u^k.
        """
        self._require_axis()
        return self._top.derivatives(u, order) - self._tip.derivatives(u, order)

    def orientation(self, u, order: int = 3) -> np.ndarray:
        """O(u) = TA/|TA| and its derivatives up to ``order`` <= 3 (Eq. 3.30, 4.51 re-derived).

        Returns shape (order + 1, N, 3) ((order + 1, 3) for scalar u); entry k is d^k O / du^k.

        Raises
        ------
        InputError
            where |TA(u)| is (numerically) zero, naming u.
        """
        if isinstance(order, bool) or not isinstance(order, (int, np.integer)) or not 0 <= order <= 3:
            raise InputError(f"orientation order must be 0, 1, 2 or 3, got {order!r}")
        scalar = np.ndim(u) == 0
        a = self.tool_axis(np.atleast_1d(u), order)
        r = np.linalg.norm(a[0], axis=1)
        scale = max(np.abs(self._tip.control_points).max(), np.abs(self._top.control_points).max(), 1.0)
        degenerate = np.flatnonzero(~(r > DEGENERATE_AXIS * scale))
        if degenerate.size:
            k = degenerate[0]
            uk = float(np.atleast_1d(u)[k])
            raise InputError(f"tool axis is degenerate at u = {uk!r}: |TA| = {float(r[k])!r} mm "
                             f"(tool tip and tool_axis_top coincide)")
        dot = lambda x, y: np.einsum("ij,ij->i", x, y)[:, None]  # noqa: E731
        r = r[:, None]
        O = np.empty_like(a)
        O[0] = a[0] / r
        if order >= 1:
            r1 = dot(a[0], a[1]) / r
            O[1] = (a[1] - r1 * O[0]) / r
        if order >= 2:
            r2 = (dot(a[1], a[1]) + dot(a[0], a[2]) - r1**2) / r
            O[2] = (a[2] - 2 * r1 * O[1] - r2 * O[0]) / r
        if order >= 3:
            r3 = (3 * dot(a[1], a[2]) + dot(a[0], a[3]) - 3 * r1 * r2) / r
            O[3] = (a[3] - 3 * r1 * O[2] - 3 * r2 * O[1] - r3 * O[0]) / r
        return O[:, 0] if scalar else O
