"""Assembly cells, one per part type, on one base (dm_control's suite: a domain per file).

* :mod:`stiffrl.sim.cells.base`: :class:`AssemblyCell`, the world, the robot, the grasp and the
  1 kHz step every task shares;
* :mod:`stiffrl.sim.cells.peg`: :class:`PegCell`, a peg into a bored block;
* :mod:`stiffrl.sim.cells.gear`: :class:`GearCell`, a gear onto a shaft, meshing with two fixed gears.

:func:`make_cell` picks the cell for a task's geometry. Adding a part type is a new file here and
one line in :data:`CELLS`.
"""

from __future__ import annotations

from stiffrl.config import Task
from stiffrl.sim.cells.base import AssemblyCell, physics_settings
from stiffrl.sim.cells.gear import GearCell
from stiffrl.sim.cells.peg import PegCell

#: The cell class for each ``geometry.kind`` of a task file.
CELLS: dict[str, type[AssemblyCell]] = {"peg_in_hole": PegCell, "gear": GearCell}


def make_cell(task: Task) -> AssemblyCell:
    """The cell for a task's geometry (``geometry.kind``): a :class:`PegCell` or a :class:`GearCell`."""
    return CELLS[task.geometry.kind](task)


__all__ = ["CELLS", "AssemblyCell", "GearCell", "PegCell", "make_cell", "physics_settings"]
