"""Typed errors of kinmodels.

Every error derives from :class:`KinmodelsError`, so a caller (the CLI, the harness) can catch
all of them in one place, and each says *what* was wrong: which plugin, which parameter,
which joint, which file and where in it.
"""

from __future__ import annotations


class KinmodelsError(Exception):
    """Base class of every error raised on purpose by kinmodels."""


class ChainError(KinmodelsError, ValueError):
    """A canonical chain is invalid (non-unit axis, non-finite value, bad tool pose, ...)."""


class StructureError(KinmodelsError, ValueError):
    """A joint structure (a string such as ``"RRPRRR"``, or the per-joint choices of a
    :class:`~kinmodels.kinematics.structure.Structure`) is malformed, or not one a model takes.
    ``model`` names the model, when one is to blame."""

    def __init__(self, message: str, *, model: str | None = None):
        super().__init__((f"model {model!r}: " if model else "") + message)
        self.model = model


class ParameterError(KinmodelsError, ValueError):
    """A model's parameter vector is wrong: its length, a non-finite value, a value out of range;
    or an argument of a function is (an unknown choice such as ``measurement="poses"``, a noise
    level that is not positive).

    ``model`` names the convention, ``parameter`` the offending parameter or argument (when one
    is to blame).
    """

    def __init__(self, message: str, *, model: str | None = None, parameter: str | None = None):
        prefix = f"model {model!r}: " if model else ""
        where = f"parameter {parameter!r}: " if parameter else ""
        super().__init__(prefix + where + message)
        self.model = model
        self.parameter = parameter


class ShapeError(KinmodelsError, ValueError):
    """An array argument (joint readings, poses) has the wrong shape."""


class ArgumentTypeError(KinmodelsError, TypeError):
    """An argument of the wrong type (a :class:`~kinmodels.kinematics.chain.Chain` expected,
    something else given); the message names the function and the type it got."""


#: Longest name an error message quotes in full: a mistyped name is short, and a message must
#: stay readable whatever was typed (a megabyte of name is cut, with its length).
MAX_SHOWN_NAME = 60


def quoted(text: str, limit: int = MAX_SHOWN_NAME) -> str:
    """``repr(text)`` for an error message, cut to ``limit`` characters with the length
    said: ``'xxx...'... (1000000 characters)``."""
    if len(text) <= limit:
        return repr(text)
    return f"{text[:limit]!r}... ({len(text)} characters)"


class UnknownNameError(KinmodelsError, LookupError):
    """A model or robot name that is not registered. The message lists close matches."""

    def __init__(self, kind: str, name: str, known: list[str] | tuple[str, ...]):
        import difflib

        # a name far longer than any known one is no typo of one: no close-match search
        close = ([] if len(name) > MAX_SHOWN_NAME
                 else [k for k in known if k.lower() == name.lower()]
                 or difflib.get_close_matches(name, list(known), n=3))  # UR10 for ur10 too
        hint = f"; did you mean {', '.join(map(repr, close))}?" if close else ""
        listing = ", ".join(sorted(known)) or "none"
        super().__init__(f"unknown {kind} {quoted(name)}{hint} (known: {listing})")
        self.kind = kind
        self.name = name

    def __str__(self) -> str:  # LookupError would quote the message otherwise
        return self.args[0]


class UnknownModelError(UnknownNameError):
    def __init__(self, name: str, known):
        super().__init__("model", name, known)


class UnknownRobotError(UnknownNameError):
    def __init__(self, name: str, known):
        super().__init__("robot", name, known)


class ExtractionError(KinmodelsError, ValueError):
    """A convention cannot express a given geometry (for example an unsupported joint kind).
    ``model`` names the convention, when the raiser knows it."""

    def __init__(self, message: str, *, model: str | None = None):
        super().__init__((f"model {model!r}: " if model else "") + message)
        self.model = model


class ModelContractError(KinmodelsError, RuntimeError):
    """A plugin's model (or robot) broke its contract: wrong output shape, NaN output, wrong
    parameter count, or an exception of its own (an ``IndexError`` from a wrong number of link
    constants) where kinmodels expects a result or a :class:`KinmodelsError`.

    ``model`` names the model (or robot), ``method`` the method that broke the contract, when
    the raiser knows them; the message then starts with both.
    """

    def __init__(self, message: str, *, model: str | None = None, method: str | None = None):
        prefix = f"model {model!r}: " if model else ""
        where = f"{method}: " if method else ""
        super().__init__(prefix + where + message)
        self.model = model
        self.method = method


class RobotContractError(ModelContractError):
    """A plugin's robot broke its contract: its loader raised, or returned no chain, or its
    joint limits have the wrong shape. ``robot`` names the robot, ``method`` the method."""

    def __init__(self, message: str, *, robot: str | None = None, method: str | None = None):
        prefix = f"robot {robot!r}: " if robot else ""
        where = f"{method}: " if method else ""
        KinmodelsError.__init__(self, prefix + where + message)
        self.model = None
        self.robot = robot
        self.method = method


class NumberTextError(KinmodelsError, ValueError):
    """A text that should hold a number does not (:func:`kinmodels.numbers.ascii_float`): not
    an ASCII decimal, or too long to be one. Callers name the file, line or option."""


class URDFError(KinmodelsError, ValueError):
    """A URDF cannot become a serial chain (unsupported joint on the path, unknown tip frame)."""


class RobotDataError(KinmodelsError, FileNotFoundError):
    """The robot description files (example-robot-data) cannot be found."""


class ChainFileError(KinmodelsError, ValueError):
    """A chain file is malformed; the message names the file and the line or field."""


class PluginError(KinmodelsError, RuntimeError):
    """A plugin failed to import or to register; names the plugin and its distribution."""


class CorrectionError(ParameterError):
    """A higher-pair joint correction is invalid: an unknown family or term, a negative degree
    or order, breakpoints unsorted, not finite or outside the joint range, a correction on a
    joint the structure does not have, or a base convention without link frames. A
    :class:`ParameterError`, so callers catching that see it too."""


class MeasurementFileError(KinmodelsError, ValueError):
    """A measurement file (or measurement set) is malformed or too small. ``file``, ``line``
    (1-based, ``None`` when the whole file is to blame) and ``column`` (a 1-based index and the
    column's header name, when one column is to blame) say where."""

    def __init__(self, message: str, *, file: str, line: int | None = None,
                 column: int | None = None, column_name: str | None = None):
        where = [str(file)]
        if line is not None:
            where.append(f"line {line}")
        if column is not None:
            where.append(f"column {column}" + (f" ({column_name})" if column_name else ""))
        super().__init__(", ".join(where) + ": " + message)
        self.file = str(file)
        self.line = line
        self.column = column
        self.column_name = column_name


class ImplausibleReadingsError(MeasurementFileError):
    """Readings implausible for the robot in their stated units (or duplicated, constant, far
    from any robot like the nominal one; :mod:`kinmodels.calibration.sanity`); ``check`` is the
    name of the check (``kinmodels.calibration.sanity.CHECKS``) that an explicit ``accept``
    would skip."""

    def __init__(self, message: str, *, file: str, check: str, line=None, column_name=None):
        super().__init__(f"{message} (if the readings are right, accept this check: "
                         f"--accept {check})", file=file, line=line, column_name=column_name)
        self.check = check


class CalibrationError(KinmodelsError, ValueError):
    """A calibration cannot be set up: an unknown parameter name to fix or free, a robot and
    measurements that do not match (joint count), an invalid option."""


class ReadingInputError(KinmodelsError, ValueError):
    """A model's per-reading inputs (joint torques, approach directions, temperature; see
    :mod:`kinmodels.model.inputs`) are missing or malformed. ``model`` names the model,
    ``input`` the input to blame."""

    def __init__(self, message: str, *, model: str | None = None, input: str | None = None):
        prefix = f"model {model!r}: " if model else ""
        where = f"input {input!r}: " if input else ""
        super().__init__(prefix + where + message)
        self.model = model
        self.input = input


class OutputFileError(KinmodelsError, OSError):
    """An output file cannot be written (its folder is missing or read-only, the disk is
    full); the message names the file and the reason. Nothing of the previous file is lost."""


class ParameterTableError(KinmodelsError, ValueError):
    """A parameter table (:mod:`kinmodels.io.param_tables`) is malformed. ``file``, ``line``
    and ``column`` (1-based, ``None`` when unknown or the whole file is to blame) and
    ``parameter`` say where."""

    def __init__(self, message: str, *, file: str, line: int | None = None,
                 column: int | None = None, parameter: str | None = None):
        where = [str(file)] + ([f"line {line}"] if line is not None else []) + (
            [f"column {column}"] if column is not None else [])
        what = f"parameter {parameter!r}: " if parameter is not None else ""
        super().__init__(", ".join(where) + ": " + what + message)
        self.file, self.line, self.column, self.parameter = str(file), line, column, parameter


class ReportError(KinmodelsError, ValueError):
    """A calibration report (:mod:`kinmodels.calibration.report`) cannot be written: an unknown
    suffix, readings that do not match the result."""


class UsageError(KinmodelsError):
    """Bad arguments to ``kinmodels conform`` (:mod:`kinmodels.conformance.conform`; exit
    code 2)."""


class OutputPathError(KinmodelsError):
    """A report path of a conformance run (:mod:`kinmodels.conformance.outputs`) that cannot or
    must not be written (exit code 2)."""


class SchedulerError(KinmodelsError):
    """The Dask scheduler of a conformance run (:mod:`kinmodels.conformance.pool`) cannot be
    reached (exit code 2)."""


class InputFileError(KinmodelsError, OSError):
    """An input file cannot be read as one (:mod:`kinmodels.io.input_files`): missing, not a
    regular file (a FIFO, a device such as ``/dev/zero``, a folder), larger than the limit for
    its kind, or not UTF-8 text (``line`` says where). ``file`` names it."""

    def __init__(self, message: str, *, file: str, line: int | None = None):
        where = f"{file}, line {line}" if line is not None else str(file)
        super().__init__(f"{where}: {message}")
        self.file, self.line = str(file), line
