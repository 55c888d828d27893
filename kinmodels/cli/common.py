"""What every command shares: exit codes, the errors that end a command, the console, the
registry of the session's plugins, and the translation of library errors into exit code 2.

Exit codes: 0 success; 1 a check did not pass (``conform``'s gates, ``fk``'s difference from
its reference beyond :data:`kinmodels.cli.kinematics.FK_TOLERANCE`); 2 usage errors, bad
input, plugin errors and models that break their contract (with a one-line message naming
what was wrong, never a traceback); 130 interrupted (``KeyboardInterrupt``).
"""

from __future__ import annotations

import functools
import os
import sys

import click
from rich.console import Console

from kinmodels.errors import ChainFileError, KinmodelsError

#: The path that means standard input (for an input) or standard output (for an output).
STDIO = "-"

EXIT_CHECK_FAILED = 1
EXIT_USAGE = 2
#: Exit code of a command stopped by KeyboardInterrupt (128 + SIGINT, as a shell reports it):
#: neither success nor a failed check, whoever raised it (the user's Ctrl-C or plugin code).
EXIT_INTERRUPTED = 130
#: Exit code of a run ended by SIGTERM (128 + 15).
EXIT_TERMINATED = 143


class KinmodelsCLIError(click.ClickException):
    exit_code = EXIT_USAGE


class CheckFailed(click.ClickException):
    """A check the command makes did not pass (exit 1)."""

    exit_code = EXIT_CHECK_FAILED


def verbosity() -> int:
    """The session's verbosity: -1 under ``--quiet``, 1 under ``--verbose``, else 0 (and 0
    outside a command)."""
    ctx = click.get_current_context(silent=True)
    obj = ctx.find_root().obj if ctx is not None else None
    return obj.get("verbosity", 0) if isinstance(obj, dict) else 0


#: The width of the tables written to a file or a pipe (a CI log) when ``COLUMNS`` does not
#: say: rich's 80 cut the levels table's chi-square to ``5.8636e…``, its exponent lost.
LOG_WIDTH = 160


def make_console(*, stderr: bool = False, result: bool = False) -> Console:
    """The console of the terminal tables: silent under ``--quiet`` unless the table is the
    command's ``result`` (a listing); on standard error when standard output carries a
    result (``--json -``, ``-o -``); :data:`LOG_WIDTH` wide where that is no terminal."""
    stream = sys.stderr if stderr else sys.stdout
    try:
        terminal = stream.isatty()
    except (AttributeError, ValueError):  # a stream put in its place, or closed
        terminal = False
    width = None if terminal or os.environ.get("COLUMNS") else LOG_WIDTH
    return Console(highlight=False, soft_wrap=True, quiet=verbosity() < 0 and not result,
                   stderr=stderr, emoji=False,  # a name between colons stays as written
                   width=width)


def info(message: str, *, stderr: bool = False) -> None:
    """A line for people (``wrote FILE``): left out under ``--quiet``."""
    if verbosity() >= 0:
        click.echo(message, err=stderr)


def detail(message: str) -> None:
    """A line of progress or detail, on standard error under ``--verbose`` only."""
    if verbosity() > 0:
        click.echo(message, err=True)


def registry_of(ctx: click.Context, *, listing: bool = False):
    """The registry of the installed plugins and those named with ``--plugin``.

    A ``--plugin`` that failed to load is a usage error naming it; an installed one that failed
    is a warning on standard error. ``listing`` (the ``plugins`` command, which shows failures
    itself) skips both."""
    from kinmodels.model.registry import load_registry

    obj = ctx.find_root().obj
    if obj.get("registry") is None:
        try:
            obj["registry"] = load_registry(extra=obj["plugins"])
        except KinmodelsError as exc:
            raise KinmodelsCLIError(str(exc)) from None
        if not listing:
            for f in installed_failures(obj["registry"]):
                click.echo(f"warning: {f} (see `kinmodels plugins`)", err=True)
    reg = obj["registry"]
    if not listing:
        raise_if_named_plugin_failed(reg)
    return reg


def installed_failures(reg) -> list:
    return [f for f in reg.failures if f.source == "entry point"]


def raise_if_named_plugin_failed(reg) -> None:
    named = [f for f in reg.failures if f.source != "entry point"]
    if named:
        raise KinmodelsCLIError("; ".join(str(f) for f in named))


def guard(fn):
    """Turn library errors into exit code 2 with their message."""

    @functools.wraps(fn)
    def wrapper(*args, **kwargs):
        try:
            return fn(*args, **kwargs)
        except KinmodelsError as exc:
            raise KinmodelsCLIError(str(exc)) from None

    return wrapper


def chain_of(ctx, robot: str | None, chain_file: str | None):
    from kinmodels.io.chain_io import load_chain
    from kinmodels.kinematics.structure import MAX_JOINTS

    if (robot is None) == (chain_file is None):
        raise KinmodelsCLIError("give exactly one of --robot NAME or --chain FILE")
    if chain_file:
        chain = load_chain(chain_file)
        if chain.n > MAX_JOINTS:
            raise ChainFileError(f"{chain_file}: joints: {chain.n} joints; models take at most "
                                 f"{MAX_JOINTS}")
        return chain
    return registry_of(ctx).robot(robot).chain()


class ArgvCommand(click.Command):
    """A command that keeps the arguments click parsed for it (``ctx.meta["kinmodels.argv"]``),
    so a report states the command line it was run with, in process (click's test runner) as
    from a shell."""

    def parse_args(self, ctx: click.Context, args: list[str]) -> list[str]:
        ctx.meta["kinmodels.argv"] = list(args)
        return super().parse_args(ctx, args)


def invocation_argv(ctx: click.Context) -> list[str]:
    """The command line of ``ctx``'s command, program first: the group's ``--plugin`` options
    (the only options the group takes) and the command's own arguments as click parsed them."""
    root = ctx.find_root()
    argv = ["kinmodels"]
    for plugin in root.params.get("plugins", ()):
        argv += ["--plugin", plugin]
    return argv + [ctx.info_name, *ctx.meta.get("kinmodels.argv", [])]
