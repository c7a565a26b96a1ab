"""``python -m hybridnav`` runs the ``hnav`` command line."""

from hybridnav.cli import main

main()
