"""``python -m trailtrack.cli``: the ``trailtrack`` command."""

from trailtrack.cli import main

main()
