"""The options every command spells the same way, as click decorators: one grammar.

* ``--position-noise LENGTH`` / ``--orientation-noise ANGLE``: the readings' noise, per
  coordinate and per component (the noise ``simulate`` draws, the noise ``calibrate``,
  ``compare`` and ``plan`` assume); default :data:`DEFAULT_POSITION_NOISE` and
  ``position-noise / L`` (``L`` the robot's characteristic length) in every command.
* ``--kind pose|point|plane``: the reading kind, as :class:`kinmodels.io.readings.Measurements`
  names it.
* ``--marker ID=x,y,z[,rx,ry,rz]``: a marker in the tool frame, units on its values
  (:func:`kinmodels.cli.inputs.parse_markers`).
* ``--json FILE``: JSON written to ``FILE``; ``--json -`` or a bare ``--json`` to standard
  output.
* ``--measurements FILE``: readings; ``-`` is standard input.

Each length and angle takes a unit (:data:`~kinmodels.io.measurements.LENGTH_UNITS`,
:data:`~kinmodels.io.measurements.ANGLE_UNITS`); a bare number is metres or radians. A former
spelling stays for one release as a hidden alias (:func:`deprecated_alias`) that warns on
standard error and names the new spelling. ``tests/cli/test_grammar.py`` checks that no two
commands spell one concept two ways; docs/cli.md is the table.
"""

from __future__ import annotations

import click

from kinmodels.cli.common import STDIO, KinmodelsCLIError
from kinmodels.cli.inputs import parse_quantity
from kinmodels.io.measurements import ANGLE_UNITS, LENGTH_UNITS

__all__ = ["STDIO", "DEFAULT_POSITION_NOISE", "KINDS", "Quantity", "LENGTH", "ANGLE",
           "deprecated_alias", "renamed_option", "noise_options", "kind_option",
           "marker_option", "json_option", "measurements_option", "warn"]

#: The noise per position coordinate that ``simulate`` draws and ``calibrate``, ``compare``
#: and ``plan`` assume when none is stated, so that a simulated job calibrated with the
#: defaults ends with residuals of about one stated noise. 0.05 mm is a laser tracker's
#: typical per-coordinate noise at a few metres (0.1 mm, the former assumption of
#: ``calibrate``, made the README's simulate-then-calibrate pair read 0.354 times it).
DEFAULT_POSITION_NOISE = "0.05mm"

#: The reading kinds of the built-in files: a marker's pose, its point, a plane contact.
KINDS = ("pose", "point", "plane")


def warn(message: str) -> None:
    """A warning on standard error (shown under ``--quiet`` too)."""
    click.echo(f"warning: {message}", err=True)


class Quantity(click.ParamType):
    """A length or an angle with an optional unit (``0.05mm``, ``2mrad``; bare numbers in
    metres and radians), converted to SI; a unit not of its kind is an error naming the
    option and the units it takes."""

    def __init__(self, kind: str, bounds: tuple[float, float] | None = None):
        self.kind = kind
        self.name = kind.upper()
        self.units = LENGTH_UNITS if kind == "length" else ANGLE_UNITS
        self.bounds = bounds

    def convert(self, value, param, ctx):
        if value is None or isinstance(value, float):
            return value
        what = param.opts[0] if param is not None else self.kind
        si = parse_quantity(value, self.units, what, bounded=self.bounds is None)
        unit = "m" if self.kind == "length" else "rad"
        if self.bounds and not si > 0:
            raise KinmodelsCLIError(f"{what}: must be positive, got {value!r}")
        if self.bounds and not self.bounds[0] <= si <= self.bounds[1]:
            low, high = self.bounds
            raise KinmodelsCLIError(f"{what}: {si:g} {unit} is outside [{low:g} {unit}, "
                                    f"{high:g} {unit}]")
        return si


LENGTH = Quantity("length")
ANGLE = Quantity("angle")
#: Bounds of a noise per position coordinate (m): below 1e-12 m it is under the double
#: round-off (~1e-16 relative) of a metre-scale pose by four decades, so it weighs round-off as
#: data; above 1 km it is no measurement (the fits compare it with the robot's size besides).
POSITION_NOISE_BOUNDS = (1e-12, 1e3)
#: Bounds of a noise per orientation component (rad): the same round-off floor; above half a
#: turn an orientation carries no information.
ORIENTATION_NOISE_BOUNDS = (1e-12, 3.141592653589793)
NOISE_LENGTH = Quantity("length", POSITION_NOISE_BOUNDS)
NOISE_ANGLE = Quantity("angle", ORIENTATION_NOISE_BOUNDS)


def _given(ctx: click.Context, name: str) -> bool:
    source = ctx.get_parameter_source(name)
    return source is not None and source.name not in ("DEFAULT", "DEFAULT_MAP")


def deprecated_alias(old: str, new: str, dest: str, *, type=None, values: dict | None = None,
                     multiple: bool = False):
    """A hidden option ``old``, the former spelling of the option ``new`` (whose parameter is
    ``dest``): given, it warns on standard error naming ``new`` and sets ``dest`` (its
    ``values`` translated by ``values``, as ``position`` -> ``point``); ``old`` and ``new``
    together are an error. Apply it above the decorator of ``new``."""
    key = ("kinmodels-alias", dest)

    def translate(value):
        return values.get(value, value) if values else value

    def callback(ctx, param, value):
        if value is None or value == ():
            return
        shown = ", ".join(map(str, value)) if multiple else value
        warn(f"{old} is deprecated and goes in the next release: use {new}"
             + (f" {translate(shown)}" if values else ""))
        value = tuple(map(translate, value)) if multiple else translate(value)
        if dest in ctx.params:  # ``new`` was processed first
            if _given(ctx, dest):
                raise KinmodelsCLIError(f"{old} is {new}: give one of them")
            ctx.params[dest] = value
        else:
            ctx.meta[key] = (old, value)

    def decorator(fn):
        choice = click.Choice(list(values)) if values else type
        return click.option(old, f"_alias_{dest}_{old.strip('-').replace('-', '_')}",
                            type=choice, multiple=multiple, hidden=True, expose_value=False,
                            callback=callback)(fn)

    return decorator


def _take_alias(dest: str):
    """The callback of an option that has a :func:`deprecated_alias`: the alias's value when
    only it was given."""
    key = ("kinmodels-alias", dest)

    def callback(ctx, param, value):
        if key in ctx.meta:
            old, alias_value = ctx.meta.pop(key)
            if _given(ctx, param.name):
                raise KinmodelsCLIError(f"{old} is {param.opts[0]}: give one of them")
            return alias_value
        return value

    return callback


def _apply(fn, decorators):
    for d in reversed(decorators):
        fn = d(fn)
    return fn


def renamed_option(new: str, dest: str, *, old: str, **kwargs):
    """``click.option(new, dest, **kwargs)`` with ``old`` its hidden former spelling
    (:func:`deprecated_alias`), for an option renamed into the grammar (``--from-urdf`` ->
    ``--urdf``)."""
    decorators = [deprecated_alias(old, new, dest, type=kwargs.get("type")),
                  click.option(new, dest, callback=_take_alias(dest), **kwargs)]
    return lambda fn: _apply(fn, decorators)


def noise_options(*, assumed: bool, aliases: tuple[str, str] | None = None):
    """``--position-noise`` and ``--orientation-noise`` (parameters ``position_noise`` and
    ``orientation_noise``, SI floats; the orientation ``None`` when not given, meaning
    ``position_noise / L``). ``assumed``: the noise a fit assumes (``calibrate``, ``compare``,
    ``plan``), else the noise drawn (``simulate``). ``aliases``: the command's former
    spellings of the two, kept hidden for one release."""
    verb = "assumed" if assumed else "drawn"
    decorators = []
    if aliases:
        old_p, old_o = aliases
        if old_p:
            decorators.append(deprecated_alias(old_p, "--position-noise", "position_noise",
                                               type=NOISE_LENGTH))
        if old_o:
            decorators.append(deprecated_alias(old_o, "--orientation-noise",
                                               "orientation_noise", type=NOISE_ANGLE))
    decorators += [
        click.option("--position-noise", type=NOISE_LENGTH, default=DEFAULT_POSITION_NOISE,
                     show_default=True, callback=_take_alias("position_noise"),
                     help=f"Noise per position coordinate, {verb} (one standard deviation: "
                          "a length, m, cm, mm, um; a bare number is metres)."),
        click.option("--orientation-noise", type=NOISE_ANGLE,
                     callback=_take_alias("orientation_noise"),
                     help=f"Noise per orientation component, {verb} (rad, mrad, urad, deg; "
                          "default position-noise / L, L the robot's characteristic "
                          "length)."),
    ]
    return lambda fn: _apply(fn, decorators)


def kind_option(*, kinds: tuple[str, ...] = KINDS, default: str = "pose",
                alias: tuple[str, dict] | None = None, help: str | None = None):
    """``--kind`` (parameter ``kind``): one of ``kinds``. ``alias``: a former spelling and its
    values' translation (``("--measurement", {"pose": "pose", "position": "point"})``)."""
    decorators = []
    if alias:
        decorators.append(deprecated_alias(alias[0], "--kind", "kind", values=alias[1]))
    decorators.append(click.option(
        "--kind", type=click.Choice(kinds), default=default, show_default=True,
        callback=_take_alias("kind"),
        help=help or "What is measured: a marker's pose or its point."))
    return lambda fn: _apply(fn, decorators)


def marker_option(help: str = "A marker's pose in the tool frame (repeatable)."):
    """``--marker ID=x,y,z[,rx,ry,rz]`` (parameter ``markers``, a tuple of texts for
    :func:`kinmodels.cli.inputs.parse_markers`)."""
    return click.option("--marker", "markers", multiple=True, metavar="ID=x,y,z[,rx,ry,rz]",
                        help=help + " An offset and, for pose readings, a rotation vector; "
                                    "units on the values (50mm, 90deg) or one unit after "
                                    "a group (50,0,100mm); bare numbers in metres and "
                                    "radians.")


def json_option(help: str = "Write the result as JSON."):
    """``--json FILE`` (parameter ``json_path``): ``-``, or ``--json`` alone, is standard
    output."""
    return click.option("--json", "json_path", metavar="FILE", is_flag=False, flag_value=STDIO,
                        type=click.Path(dir_okay=False, allow_dash=True),
                        help=help + " FILE '-' (or --json alone) is standard output.")


def measurements_option(required: bool = True):
    """``--measurements FILE`` (parameter ``meas_file``): ``-`` is standard input."""
    return click.option("--measurements", "meas_file", required=required, metavar="FILE",
                        type=click.Path(dir_okay=False, allow_dash=True),
                        help="Readings (.csv or .json; '-' reads CSV or JSON from standard "
                             "input).")
