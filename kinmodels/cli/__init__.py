"""The command line: :mod:`kinmodels.cli.main` (the group), one module per command,
:mod:`kinmodels.cli.common` (what they share)."""
