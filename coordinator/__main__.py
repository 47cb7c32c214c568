"""``python -m coordinator`` runs the ``locoman`` app (same as the console script)."""

from coordinator.cli import main

main()
