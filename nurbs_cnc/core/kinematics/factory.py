"""The kinematic model of a machine."""
from __future__ import annotations

from nurbs_cnc.core.kinematics.base import KinematicModel
from nurbs_cnc.core.kinematics.table_tilting_ac import TableTiltingAC
from nurbs_cnc.core.kinematics.xy_table import XYTable
from nurbs_cnc.core.machine import Machine, load_machine

MODELS = {XYTable.kinematics: XYTable, TableTiltingAC.kinematics: TableTiltingAC}


def kinematics_for(machine: Machine | str, **options) -> KinematicModel:
    """XYTable or TableTiltingAC for a Machine (or a machine name / path, via load_machine).

    ``options`` go to the model (e.g. ``singular_tol`` for the A/C machine, ``z_plane`` for the table).
    """
    if not isinstance(machine, Machine):
        machine = load_machine(machine)
    return MODELS[machine.kinematics](machine, **options)
