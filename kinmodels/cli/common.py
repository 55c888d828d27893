"""What every command shares: exit codes, the errors that end a command, the console, the
registry of the session's plugins, and the translation of library errors into exit code 2.

Exit codes: 0 success; 1 a check did not pass (``conform``'s gates, ``fk``'s difference from
its reference beyond :data:`kinmodels.cli.kinematics.FK_TOLERANCE`); 2 usage errors, bad
input, plugin errors and models that break their contract (with a one-line message naming
what was wrong, never a traceback); 130 interrupted (``KeyboardInterrupt``).
"""

from __future__ import annotations

import functools

import click
from rich.console import Console

from kinmodels.errors import ChainFileError, KinmodelsError

EXIT_CHECK_FAILED = 1
EXIT_USAGE = 2
#: Exit code of a command stopped by KeyboardInterrupt (128 + SIGINT, as a shell reports it):
#: neither success nor a failed check, whoever raised it (the user's Ctrl-C or plugin code).
EXIT_INTERRUPTED = 130


class KinmodelsCLIError(click.ClickException):
    exit_code = EXIT_USAGE


class CheckFailed(click.ClickException):
    """A check the command makes did not pass (exit 1)."""

    exit_code = EXIT_CHECK_FAILED


def make_console() -> Console:
    return Console(highlight=False, soft_wrap=True)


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


