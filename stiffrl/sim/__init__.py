"""The simulated assembly cell: the only code that imports pybullet (once, quietly: ``_bullet``).

* ``cells/``: the cell the episode loop drives — ``base.py`` (world, robot, grasp, the 1 kHz step),
  ``peg.py``, ``gear.py``, and :func:`stiffrl.sim.cells.make_cell`;
* ``scene.py`` (the peg and the hole block), ``gear.py`` (the gears and the shaft), ``bodies.py``
  (free bodies and mesh files they share): the builders;
* ``contact.py`` (contact wrench, geometric overlap), ``robot.py`` (the xArm6), ``grasp.py``,
  ``sensor.py``, ``world.py`` (physics settings), ``units.py`` (the world's length unit).

Lengths are SI at this package's boundary; the world itself is in millimetres by default.
"""
