"""X-Y table identity kinematics and the model factory."""
from __future__ import annotations

import numpy as np
import pytest

from nurbs_cnc.core.errors import InputError, LimitError
from nurbs_cnc.core.kinematics import TableTiltingAC, XYTable, kinematics_for, to_arc_length
from nurbs_cnc.core.machine import load_machine


@pytest.fixture(scope="module")
def table():
    return kinematics_for(load_machine("xy_table"))


def test_factory_picks_the_model():
    assert type(kinematics_for("xy_table")) is XYTable
    assert type(kinematics_for("lamb_xy")) is XYTable
    model = kinematics_for(load_machine("five_axis_trt"), singular_tol=1e-7)
    assert type(model) is TableTiltingAC and model.singular_tol == 1e-7
    assert model.axis_names == ("x", "y", "z", "a", "c") and model.n_axes == 5


def test_identity_and_round_trip(table):
    rng = np.random.default_rng(5)
    C = np.column_stack([rng.uniform(0, 300, (50, 2)), np.full(50, 12.5)])
    res = table.inverse(C, np.tile([0.0, 0.0, 1.0], (50, 1)))
    assert res.Q.shape == (50, 2) and np.array_equal(res.Q, C[:, :2])
    assert not np.shares_memory(res.Q, C)
    tip, axis = table.forward(res.Q)
    assert np.array_equal(tip[:, :2], C[:, :2]) and np.all(tip[:, 2] == 0.0) and np.all(axis == [0, 0, 1])
    assert np.all(XYTable(load_machine("xy_table"), z_plane=12.5).forward(res.Q).C == C)


def test_derivatives_are_those_of_x_and_y(table):
    u = np.linspace(0, 1, 20)
    C = np.column_stack([100 + 50 * np.cos(u), 100 + 30 * np.sin(u), np.zeros_like(u)])
    C1 = np.column_stack([-50 * np.sin(u), 30 * np.cos(u), np.zeros_like(u)])
    C2 = np.column_stack([-50 * np.cos(u), -30 * np.sin(u), np.zeros_like(u)])
    Cd = np.stack([C, C1, C2, -C1])
    res = table.inverse_derivatives(Cd)
    assert np.array_equal(res.derivatives, Cd[:, :, :2])
    Qs = to_arc_length(res.derivatives, Cd)
    assert np.allclose(np.linalg.norm(Qs[1], axis=1), 1.0, rtol=1e-15)  # unit tangent in s


def test_xy_errors(table):
    C = np.column_stack([np.linspace(10, 20, 5), np.full(5, 10.0), np.zeros(5)])
    C[3, 2] = 0.01
    with pytest.raises(InputError, match=r"C\[3\] has z = 0.01 mm but C\[0\] has z = 0 mm; an X-Y table has no Z"):
        table.inverse(C)
    C[3, 2] = 0.0
    O = np.tile([0.0, 0.0, 1.0], (5, 1))
    O[1] = [0.0, 0.6, 0.8]
    with pytest.raises(InputError, match=r"O\[1\] = .*cannot tilt the tool"):
        table.inverse(C, O)
    C[4, 0] = 301.0
    with pytest.raises(LimitError, match=r"axis 'x' leaves its stroke \[0, 300\] mm at sample 4: 301"):
        table.inverse(C)
    with pytest.raises(InputError, match="takes no kinematic offsets"):
        import dataclasses
        XYTable(dataclasses.replace(load_machine("xy_table"), offsets={"L_c_w": (0, 0, 0)}))
