"""``python -m kinmodels`` runs the command-line interface."""

from kinmodels.cli.main import main

main()
