"""``python -m stiffrl`` is the ``stiffrl`` command."""

from stiffrl.cli import app

app()
