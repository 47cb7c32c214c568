"""``python -m coordinator`` runs the ``locoman`` app (same as the console script)."""

from locoman.coordinator.cli import main

main()
