"""``python -m stiffrl`` is the ``stiffrl`` command."""

from stiffrl.cli import main_entry

main_entry()
