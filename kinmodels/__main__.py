"""``python -m kinmodels`` runs the command-line interface (:func:`kinmodels.cli.run`)."""

from kinmodels.cli import run

run()
