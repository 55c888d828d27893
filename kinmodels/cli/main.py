"""The ``kinmodels`` command: a thin layer over the library, one module per command over
:mod:`kinmodels.cli.common` (exit codes there).

Loading a plugin runs its code, in this process: a plugin that hangs at import hangs the
command (no time limit can interrupt an import in process). A plugin named with ``--plugin``
that fails to load is an error (exit 2, the failure on standard error) for every command; an
installed plugin that fails is a warning on standard error, and ``kinmodels plugins`` lists
it.
"""

from __future__ import annotations

import sys

import click

from kinmodels import __version__
from kinmodels.cli.calibrate import calibrate_cmd
from kinmodels.cli.catalogue import models_cmd, plugins_cmd, robots_cmd
from kinmodels.cli.common import EXIT_INTERRUPTED
from kinmodels.cli.compare import compare_cmd
from kinmodels.cli.conform import conform_cmd
from kinmodels.cli.convert import convert_cmd
from kinmodels.cli.kinematics import export_cmd, fk_cmd
from kinmodels.cli.plan import plan_cmd
from kinmodels.cli.simulate import simulate_cmd


class _KinmodelsGroup(click.Group):
    """The command group: a KeyboardInterrupt ends any command with :data:`EXIT_INTERRUPTED`
    (click's default, 1, would read as a failed check)."""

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
@click.version_option(__version__, prog_name="kinmodels")
@click.pass_context
def main(ctx: click.Context, plugins: tuple[str, ...]) -> None:
    """Kinematic conventions for robot calibration, as plugins, judged by a harness."""
    ctx.obj = {"plugins": plugins, "registry": None}



for _command in (plugins_cmd, models_cmd, robots_cmd, conform_cmd, fk_cmd, export_cmd, plan_cmd,
                 simulate_cmd, calibrate_cmd, compare_cmd, convert_cmd):
    main.add_command(_command)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
