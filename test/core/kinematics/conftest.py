"""Oracles for the kinematics tests: truncated Taylor arithmetic (exact derivatives of analytic
curves, independent of the code under test), finite-difference weights, and two test paths."""
from __future__ import annotations

import dataclasses
import math
from types import SimpleNamespace

import numpy as np
import pytest

from nurbs_cnc.core.machine import load_machine

ORDER = 3


class Jet:
    """Truncated Taylor series in u to 3rd order over N samples: t[k] = f^(k)(u) / k!, shape (4, N)."""

    def __init__(self, t):
        self.t = np.asarray(t, dtype=float)

    @classmethod
    def variable(cls, u):
        u = np.asarray(u, dtype=float)
        return cls([u, np.ones_like(u), np.zeros_like(u), np.zeros_like(u)])

    @classmethod
    def const(cls, value, like):
        t = np.zeros_like(like.t)
        t[0] = value
        return cls(t)

    def _lift(self, other):
        return other if isinstance(other, Jet) else Jet.const(other, self)

    def __add__(self, other):
        return Jet(self.t + self._lift(other).t)

    __radd__ = __add__

    def __neg__(self):
        return Jet(-self.t)

    def __sub__(self, other):
        return Jet(self.t - self._lift(other).t)

    def __rsub__(self, other):
        return Jet(self._lift(other).t - self.t)

    def __mul__(self, other):
        if not isinstance(other, Jet):
            return Jet(self.t * other)
        a, b = self.t, other.t
        return Jet([sum(a[i] * b[k - i] for i in range(k + 1)) for k in range(ORDER + 1)])

    __rmul__ = __mul__

    def __truediv__(self, other):
        if not isinstance(other, Jet):
            return Jet(self.t / other)
        a, b = self.t, other.t
        q = []
        for k in range(ORDER + 1):
            q.append((a[k] - sum(b[i] * q[k - i] for i in range(1, k + 1))) / b[0])
        return Jet(q)

    def _compose(self, d):
        """f(self) from f and its first three derivatives d = [f, f', f'', f'''] at self's value."""
        delta = Jet(np.concatenate([np.zeros_like(self.t[:1]), self.t[1:]]))
        out = Jet.const(d[0], self)
        power = Jet.const(1.0, self)
        for n in range(1, ORDER + 1):
            power = power * delta
            out = out + power * (d[n] / math.factorial(n))
        return out

    def derivatives(self):
        """(4, N): f, f', f'', f'''."""
        return self.t * np.array([math.factorial(k) for k in range(ORDER + 1)])[:, None]


def sin(x):
    v = x.t[0]
    return x._compose([np.sin(v), np.cos(v), -np.sin(v), -np.cos(v)])


def cos(x):
    v = x.t[0]
    return x._compose([np.cos(v), -np.sin(v), -np.cos(v), np.sin(v)])


def sqrt(x):
    v = x.t[0]
    return x._compose([np.sqrt(v), 0.5 * v ** -0.5, -0.25 * v ** -1.5, 0.375 * v ** -2.5])


def arccos(x):
    v = x.t[0]
    w = 1.0 - v ** 2
    return x._compose([np.arccos(v), -w ** -0.5, -v * w ** -1.5, -(1.0 + 2.0 * v ** 2) * w ** -2.5])


def arctan(x):
    v = x.t[0]
    w = 1.0 + v ** 2
    return x._compose([np.arctan(v), 1.0 / w, -2.0 * v / w ** 2, (6.0 * v ** 2 - 2.0) / w ** 3])


def vec_derivs(components):
    """Three Jets -> (4, N, 3) value and derivatives."""
    return np.stack([c.derivatives() for c in components], axis=2)


def rotate_x(v, a):
    ca, sa = cos(a), sin(a)
    return [v[0], ca * v[1] - sa * v[2], sa * v[1] + ca * v[2]]


def rotate_z(v, c):
    cc, sc = cos(c), sin(c)
    return [cc * v[0] - sc * v[1], sc * v[0] + cc * v[1], v[2]]


def expected_axes(tip, A, C, offsets):
    """Jets of (x, y, z, a, c) by Eq. 4.42 written out with Jet arithmetic (the oracle of the tests)."""
    L = {k: np.asarray(offsets.get(k, (0.0, 0.0, 0.0)), dtype=float) for k in ("L_Ty_a", "L_a_c", "L_c_w", "L_Tz_t")}
    p = [tip[i] + L["L_c_w"][i] for i in range(3)]
    p = rotate_z(p, C)
    p = [p[i] + L["L_a_c"][i] for i in range(3)]
    p = rotate_x(p, A)
    sign = (-1.0, -1.0, 1.0)
    xyz = [(p[i] + (L["L_Ty_a"][i] - L["L_Tz_t"][i])) * sign[i] for i in range(3)]
    return np.stack([j.derivatives() for j in xyz + [A, C]], axis=2)


def fd_weights(nodes, order):
    """Weights w with sum_j w_j f(x0 + nodes_j h) ~ h^order f^(order)(x0), exact for polynomials of
    degree < len(nodes) (solves the moment equations)."""
    nodes = np.asarray(nodes, dtype=float)
    V = np.vander(nodes, increasing=True).T
    rhs = np.zeros(nodes.size)
    rhs[order] = math.factorial(order)
    return np.linalg.solve(V, rhs)


@dataclasses.dataclass
class Case:
    """An analytic path: ``at(u)`` -> (C, O) positions and unit orientations, ``jets(u)`` -> Jets."""

    machine: object
    u: np.ndarray
    jets: object
    branch: str

    def at(self, u):
        tip, O, *_ = self.jets(u)
        return np.stack([c.t[0] for c in tip], axis=1), np.stack([c.t[0] for c in O], axis=1)

    def derivs(self, u=None):
        tip, O, *_ = self.jets(self.u if u is None else u)
        return vec_derivs(tip), vec_derivs(O)


def spiral_jets(u):
    """Eq. 4.96: tool tip, Eq. 4.32 orientation from the printed A(u), C(u), and those A, C."""
    U = Jet.variable(u)
    A = -arccos(sin(U) / math.sqrt(5.0))
    C = -arctan(cos(U) / math.sqrt(5.0))
    tip = [15.0 * cos(U) + 5.0 * sin(U), 15.0 * sin(U) - 5.0 * cos(U), 15.0 * U]
    sA = sin(A)
    O = [sA * sin(C), sA * cos(C), cos(A)]
    return tip, O, A, C


OFFSETS = {"L_Ty_a": (12.5, -40.0, 85.0), "L_a_c": (3.0, 7.5, -60.0), "L_c_w": (-20.0, 15.0, 35.0),
           "L_Tz_t": (1.5, -2.0, 150.0)}


def winding_jets(u):
    """A smooth curve whose tool axis winds twice about the C axis (C passes +-pi) at tilts 0.3-0.7."""
    U = Jet.variable(u)
    tip = [40.0 * cos(0.7 * U) + 6.0 * sin(2.3 * U) + 5.0, 30.0 * sin(1.1 * U) - 4.0 * cos(3.1 * U),
           10.0 * sin(0.9 * U) + 2.0 * U - 20.0]
    phi = 3.0 * U + 0.5 * sin(2.0 * U)
    r = 0.6 + 0.2 * sin(1.7 * U)
    TA = [r * sin(phi), r * cos(phi), Jet.const(1.0, U) + 0.1 * cos(1.3 * U)]
    norm = sqrt(TA[0] * TA[0] + TA[1] * TA[1] + TA[2] * TA[2])
    O = [t / norm for t in TA]
    return tip, O


@pytest.fixture(scope="session")
def trt():
    return load_machine("five_axis_trt")


@pytest.fixture(scope="session")
def trt_offsets(trt):
    return dataclasses.replace(trt, offsets=dict(OFFSETS))


@pytest.fixture(scope="session")
def spiral(trt):
    return Case(machine=trt, u=np.linspace(0.0, 4.0 * np.pi, 100), jets=spiral_jets, branch="negative")


@pytest.fixture(scope="session")
def winding(trt_offsets):
    return Case(machine=trt_offsets, u=np.linspace(0.0, 2.0 * np.pi, 60), jets=winding_jets, branch="auto")


@pytest.fixture(scope="session")
def oracle():
    return SimpleNamespace(Jet=Jet, sin=sin, cos=cos, sqrt=sqrt, arccos=arccos, arctan=arctan, vec_derivs=vec_derivs,
                           expected_axes=expected_axes, fd_weights=fd_weights, spiral_jets=spiral_jets,
                           winding_jets=winding_jets, OFFSETS=OFFSETS)
