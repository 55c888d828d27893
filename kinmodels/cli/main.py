"""The ``kinmodels`` command: a thin layer over the library, one module per command over
:mod:`kinmodels.cli.common` (exit codes there).

Loading a plugin runs its code, in this process: a plugin that hangs at import hangs the
command (no time limit can interrupt an import in process). A plugin named with ``--plugin``
that fails to load is an error (exit 2, the failure on standard error) for every command; an
installed plugin that fails is a warning on standard error, and ``kinmodels plugins`` lists
it.
"""

from __future__ import annotations

import gc
import importlib

import click

from kinmodels import __version__
from kinmodels.cli.common import EXIT_INTERRUPTED

#: Each command and where it lives (``module:function`` under :mod:`kinmodels.cli`), imported
#: when it runs: a command pays only for its own imports (``fk`` never loads the
#: calibration's scipy, ``calibrate`` never the harness).
COMMANDS = {
    "plugins": "catalogue:plugins_cmd", "models": "catalogue:models_cmd",
    "robots": "catalogue:robots_cmd", "conform": "conform:conform_cmd",
    "fk": "kinematics:fk_cmd", "export": "kinematics:export_cmd", "plan": "plan:plan_cmd",
    "simulate": "simulate:simulate_cmd", "calibrate": "calibrate:calibrate_cmd",
    "compare": "compare:compare_cmd", "convert": "convert:convert_cmd",
}


#: Whether this process is the ``kinmodels`` executable (:func:`run`), not a caller of
#: :func:`main` in its own process (a test, a notebook).
_EXECUTABLE = False


def command(name: str) -> click.Command:
    """The click command ``name`` of :data:`COMMANDS`, imported. In the executable
    (:func:`kinmodels.cli.run`), what the imports made is then frozen out of the garbage
    collector, which the executable kept off while they ran, and the collector is turned
    on for the command: those objects live until the process ends, and neither a collection
    during the imports, nor during the command, nor the one at exit need walk them (tens of
    milliseconds of a command's half second)."""
    module, _, attribute = COMMANDS[name].partition(":")
    found = getattr(importlib.import_module(f"kinmodels.cli.{module}"), attribute)
    if _EXECUTABLE:
        gc.freeze()
        gc.enable()
    return found


class _KinmodelsGroup(click.Group):
    """The command group: a KeyboardInterrupt ends any command with :data:`EXIT_INTERRUPTED`
    (click's default, 1, would read as a failed check)."""

    def list_commands(self, ctx: click.Context) -> list[str]:
        return sorted(COMMANDS)

    def get_command(self, ctx: click.Context, name: str) -> click.Command | None:
        return command(name) if name in COMMANDS else None

    def invoke(self, ctx: click.Context):
        try:
            return super().invoke(ctx)
        except KeyboardInterrupt:
            click.echo("kinmodels: interrupted", err=True)
            raise click.exceptions.Exit(EXIT_INTERRUPTED) from None


@click.group(cls=_KinmodelsGroup, context_settings={"help_option_names": ["-h", "--help"]})
@click.option("--plugin", "plugins", multiple=True, metavar="MODULE|FILE.py",
              help="Load a plugin from a module or a .py file (repeatable). Loading a plugin "
                   "runs its code.")
@click.option("-q", "--quiet", is_flag=True,
              help="Leave out the terminal tables and 'wrote' lines; errors and warnings stay.")
@click.option("-v", "--verbose", is_flag=True, help="Add progress and details on standard error.")
@click.version_option(__version__, "-V", "--version", prog_name="kinmodels")
@click.pass_context
def main(ctx: click.Context, plugins: tuple[str, ...], quiet: bool, verbose: bool) -> None:
    """Kinematic conventions for robot calibration, as plugins, judged by a harness.

    Shell completion: eval "$(_KINMODELS_COMPLETE=bash_source kinmodels)" (zsh_source,
    fish_source for those shells); see docs/cli.md."""
    if quiet and verbose:
        raise click.UsageError("give --quiet or --verbose, not both")
    ctx.obj = {"plugins": plugins, "registry": None,
               "verbosity": -1 if quiet else 1 if verbose else 0}


def run() -> None:
    """:func:`main` as a process of its own (:func:`kinmodels.cli.run`, the executable)."""
    global _EXECUTABLE
    _EXECUTABLE = True
    main()


if __name__ == "__main__":  # pragma: no cover
    run()
