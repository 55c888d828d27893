"""One cell of the conformance table: a property measured over a family for one model.

Pure Python (no pytest): ``kinmodels conform`` calls :func:`measure_cell` in its worker
processes, the pytest suite calls it in the test, and it serves programmatic use.

Who is charged for what (the checks call model code through a helper that turns any exception
of a plugin into :class:`~kinmodels.errors.ModelContractError`): a
:class:`~kinmodels.errors.KinmodelsError` escaping a check fails that geometry, charged to the
model; any other ``Exception`` escaping a check is a bug of the harness, and the cell is a
harness error (no verdict on the model). A check that runs past ``Options.check_timeout``
ends its cell, charged to the model as timed out.
"""

from __future__ import annotations

import json
import math
import re
import shlex
import signal
import threading
import time
import traceback
import zlib
from collections import Counter
from contextlib import contextmanager
from dataclasses import dataclass, field

import numpy as np
from hypothesis import strategies as st
from hypothesis.errors import InvalidArgument

from kinmodels.errors import KinmodelsError, ParameterError
from kinmodels.io.chain_io import chain_to_json
from kinmodels.kinematics.screw import vector_from_rotation
from kinmodels.model.checked import checked

from . import partner_memo, strategies
from .cases import Case
from .completeness import check_completeness
from .describe import describe_chain
from .equivalence import check_equivalence
from .higher_pair import check_higher_pair, dependence_finding
from .proportionality import check_proportionality
from .results import PROPERTIES, CellResult, Measurement
from .sample import SHRINK_DRAWS, SHRINK_EVALUATIONS, measure_family

#: Geometries drawn per family and property, by default.
DEFAULT_SAMPLES = 20
#: Longest time limit of one check, seconds (a day). The limit arms ``signal.setitimer`` in
#: the worker, which overflows the platform's ``time_t`` between 2**31 s and 1e10 s on Linux,
#: and a check measures one geometry in milliseconds: a limit of more than a day is a typo, not
#: a limit.
MAX_CHECK_TIMEOUT = 86400.0
#: Seconds one check of one geometry may take. Generous: the slowest built-in check (a
#: higher-pair model's complex-step Jacobian over ~150 parameters) takes well under a second.
DEFAULT_CHECK_TIMEOUT = 60.0
#: The family of the geometries given as chain files (``--chain FILE``), replaying
#: counterexamples.
CHAIN_FAMILY = "chain"


@dataclass
class Options:
    """What a conformance run measures."""

    samples: int = DEFAULT_SAMPLES
    seed: int = 0
    structure: str | None = None  # narrow the drawn families to one joint structure
    robots: tuple[str, ...] = ()  # narrow the catalogue family to these robots
    families: tuple[str, ...] = strategies.FAMILIES
    shrink_evaluations: int = SHRINK_EVALUATIONS
    shrink_draws: int = SHRINK_DRAWS
    others: dict = field(default_factory=dict)  # name -> Model, for equivalence
    check_timeout: float | None = DEFAULT_CHECK_TIMEOUT  # seconds; None: no limit
    chains: tuple = ()  # (label, Chain) pairs: the geometries of the "chain" family


class CheckTimedOut(BaseException):
    """Raised by the alarm in a check that outlived its time (a BaseException, so that a
    plugin's ``except Exception`` cannot swallow it)."""


class _HarnessFault(BaseException):
    """Carries an exception of the harness's own code out of Hypothesis without shrinking."""

    def __init__(self, exc: BaseException):
        super().__init__(exc)
        self.exc = exc


#: Set by a worker process: called with ``time.monotonic()`` when a check starts and 0.0 when
#: it ends, so the process that runs the pool can kill a check the alarm could not stop.
check_clock = None


def running_code(model: str, partner: str | None) -> str:
    """Whose code a check of ``model`` was running, for a time limit's or a crash's message:
    ``partner``'s (a model equivalence maps into and from) if set."""
    if partner and partner != model:
        return f"partner model {partner!r}'s code, in a check of {model},"
    return f"a check of {model}"


def is_joint_error_model(model) -> bool:
    """Whether the harness runs its higher-pair checks on ``model``."""
    return checked(model).higher_pair


def inapplicable_properties(model) -> dict[str, str]:
    """Property -> the reason it does not apply to ``model`` (the model says)."""
    return checked(model).inapplicable_properties()


def equivalence_partners(models: dict) -> dict:
    """The models equivalence compares against: those to which equivalence applies (a model
    that cannot say is left out here; its own cells record why)."""
    partners = {}
    for name, m in models.items():
        try:
            if not is_joint_error_model(m) and "equivalence" not in inapplicable_properties(m):
                partners[name] = m
        except KinmodelsError:  # a model that cannot say: its own cells record why
            continue
    return partners


def family_strategy(family: str, options: Options, registry=None):
    """The strategy drawing ``family``'s geometries under ``options``."""
    if family == CHAIN_FAMILY:
        if not options.chains:
            raise InvalidArgument("no chain file given")
        return st.sampled_from([Case(chain, CHAIN_FAMILY, f"the chain of {label}",
                                     {"file": str(label)}, chain.characteristic_length())
                                for label, chain in options.chains])
    if family == "catalogue":
        return strategies.cases(family, robots=list(options.robots) or None, registry=registry)
    return strategies.cases(family, **({"structure": options.structure}
                                       if options.structure else {}))


@contextmanager
def _alarm(timeout: float | None):
    """Arms SIGALRM for the checks of a cell where it can (the main thread of a POSIX
    process); yields whether it did."""
    # a longer limit than setitimer takes is left to the pool's kill (``conform`` refuses it)
    usable = (timeout is not None and timeout <= MAX_CHECK_TIMEOUT
              and hasattr(signal, "setitimer")
              and threading.current_thread() is threading.main_thread())
    # an alarm someone else set (pytest-timeout's, in the pytest door) is left alone: it
    # then bounds the checks instead
    if usable and (signal.getsignal(signal.SIGALRM) not in (signal.SIG_DFL, signal.SIG_IGN)
                   or signal.getitimer(signal.ITIMER_REAL)[0] > 0):
        usable = False
    if not usable:
        yield False
        return

    def on_alarm(signum, frame):  # the partner whose code runs is read now, not unwound
        raise CheckTimedOut(partner_memo.running)

    previous = signal.signal(signal.SIGALRM, on_alarm)
    try:
        yield True
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, previous)


def _guarded(check, model, timeout: float | None, armed: bool):
    """``check`` with its charges sorted out: a kinmodels error fails the geometry, another
    exception is the harness's (carried out as :class:`_HarnessFault`), a timeout ends the
    cell (:class:`CheckTimedOut` with the geometry)."""

    def guarded(case, rng):
        if check_clock:
            check_clock(time.monotonic())
        try:
            if armed:
                signal.setitimer(signal.ITIMER_REAL, timeout)
            try:
                return check(case, rng)
            finally:
                if armed:
                    signal.setitimer(signal.ITIMER_REAL, 0)
        except CheckTimedOut as exc:
            partner = exc.args[0] if exc.args else None
            out = CheckTimedOut(f"{running_code(model.name, partner)} ran longer than "
                                f"{timeout:g} s on {case.description}")
            out.partner = partner if partner != model.name else None
            raise out from None
        except KinmodelsError as exc:
            return Measurement.from_error(exc, 0.0, case, model.name)
        except Exception as exc:  # noqa: BLE001 - not the plugin's: see the module docstring
            raise _HarnessFault(exc) from exc
        finally:
            if check_clock:
                check_clock(0.0)

    return guarded


def _shrink_budget(model, options: Options) -> int:
    """Checks of a higher-pair model cost a complex-step pass over ~150 parameters each: a
    quarter of the shrinking budget keeps its run within the same time as a convention's."""
    if is_joint_error_model(model):
        return max(10, options.shrink_evaluations // 4)
    return options.shrink_evaluations


def _rng_for(seed: int, family: str) -> np.random.Generator:
    return np.random.default_rng(cell_seed(seed, "dependence", family))


def cell_seed(seed: int, prop: str, family: str) -> int:
    """The same geometries for every model, so that models are compared on equal ground."""
    return zlib.crc32(f"{seed}/{prop}/{family}".encode())


def _check_for(model, prop: str, options: Options):
    if is_joint_error_model(model):
        return lambda case, rng: check_higher_pair(model, case, rng)
    if prop == "completeness":
        return lambda case, rng: check_completeness(model, case, rng)
    if prop == "equivalence":
        others = {n: m for n, m in options.others.items() if n != model.name}
        return lambda case, rng: check_equivalence(model, others, case, rng)
    return lambda case, rng: check_proportionality(model, case, rng)


def _harness_error_text(exc: BaseException) -> str:
    frame = traceback.extract_tb(exc.__traceback__)[-1:] if exc.__traceback__ else []
    where = f" at {frame[0].filename}:{frame[0].lineno}" if frame else ""
    return (f"harness error (a bug in kinmodels, not a verdict on the model): "
            f"{type(exc).__name__}: {exc}{where}")


def measure_cell(model, prop: str, family: str, options: Options, registry=None) -> CellResult:
    """Measure ``prop`` for ``model`` over ``options.samples`` geometries of ``family``.

    Always returns a record. The model's own exceptions, ``SystemExit`` included, reach the
    checks as broken contracts (its facade's plugin boundary); ``KeyboardInterrupt`` and a
    process that dies propagate (the worker running the cell charges the latter as
    crashed)."""
    if prop not in PROPERTIES:
        raise ParameterError(f"unknown property {prop!r} (known: {', '.join(PROPERTIES)})",
                             parameter="prop")
    try:
        reasons = inapplicable_properties(model)
    except KinmodelsError as exc:  # the model's own failure, in its plugin boundary
        return CellResult.crashed(model.name, prop, family, f"broken model: {exc}")
    if prop in reasons:
        return CellResult(model.name, prop, family, 0, 0, applicable=False,
                          note=str(reasons[prop]), status="not-applicable")
    try:
        strategy = family_strategy(family, options, registry)
    except InvalidArgument as exc:  # e.g. --structure R has no pair of joints to relate
        return CellResult(model.name, prop, family, 0, 0, applicable=False,
                          note=f"{family} family not drawn: {exc}", status="not-applicable")
    try:
        with _alarm(options.check_timeout) as armed:
            return _measured(model, prop, family, options, strategy, armed)
    except CheckTimedOut as exc:
        if getattr(exc, "partner", None):  # the partner's code hung: no verdict on this model
            return CellResult.partner_failed(model.name, prop, family, f"timed out: {exc}")
        return CellResult.crashed(model.name, prop, family, f"timed out: {exc}")
    except _HarnessFault as fault:
        return CellResult.harness_error(model.name, prop, family, _harness_error_text(fault.exc))
    except KinmodelsError as exc:  # from the model, outside a check (the dependence finding)
        return CellResult.crashed(model.name, prop, family, f"broken model: {exc}")
    except Exception as exc:  # noqa: BLE001 - the harness's own code
        return CellResult.harness_error(model.name, prop, family, _harness_error_text(exc))


def _measured(model, prop, family, options, strategy, armed) -> CellResult:
    check = _guarded(_check_for(model, prop, options), model, options.check_timeout, armed)
    run = measure_family(check, strategy, count=options.samples,
                         seed=cell_seed(options.seed, prop, family),
                         shrink_evaluations=_shrink_budget(model, options),
                         shrink_draws=options.shrink_draws)
    measurements = [m for _, m in run.measured]
    worst = max(measurements, key=lambda m: (not m.passed, m.value), default=None)
    counterexample = geometry = None
    if run.counterexample:
        case, m = run.counterexample
        counterexample = (f"{'minimal' if run.shrunk else 'worst'} failing geometry: "
                          f"{case.description} [{describe_chain(case.chain)}]: {m.message}")
        geometry = counterexample_geometry(model.name, prop, case, m, run.shrunk, family)
    extra = {}
    if is_joint_error_model(model) and run.measured:
        extra["dependence"] = dependence_finding(model, run.measured[0][0],
                                                 _rng_for(options.seed, family))
    methods = Counter(m.details["jacobian"]["method"] for m in measurements
                      if isinstance(m.details.get("jacobian"), dict)
                      and "method" in m.details["jacobian"])
    if methods:  # how the identification Jacobians were differentiated, for the report
        extra["jacobian_methods"] = dict(methods)
        reasons = [m.details["jacobian"].get("reason") for m in measurements
                   if isinstance(m.details.get("jacobian"), dict)
                   and m.details["jacobian"].get("method") == "central"]
        if reasons and reasons[0]:
            extra["jacobian_fallback_reason"] = reasons[0]
    ranks = [m.details["rank"] for m in measurements if "rank" in m.details]
    if ranks:
        extra["rank"] = ranks[0]
        extra["redundant_counts"] = dict(Counter(n for r in ranks for n in r["redundant"]))
        extra["rank_min"] = min(r["rank_pose"] for r in ranks)
        extra["rank_max"] = max(r["rank_pose"] for r in ranks)
    return CellResult(model.name, prop, family, len(measurements),
                      sum(m.passed for m in measurements),
                      worst.to_dict() if worst else None, counterexample, extra=extra,
                      geometry=geometry)


def counterexample_file(model: str, prop: str, family: str) -> str:
    """The name ``--save-counterexamples DIR`` gives a cell's chain file in DIR."""
    return re.sub(r"[^A-Za-z0-9_.+-]", "_", f"{model}--{prop}--{family}.json")


def replay_argv(model: str, prop: str, chain_file: str, plugins=(), seed: int = 0
                ) -> list[str]:
    """The command line that measures ``prop`` of ``model`` on the geometry of a chain file,
    loading the ``plugins`` (modules or ``.py`` files, as given) the model and its equivalence
    partners came from."""
    argv = ["kinmodels"]
    for plugin in dict.fromkeys(str(p) for p in plugins):
        argv += ["--plugin", plugin]
    argv += ["conform", model, "--chain", str(chain_file), "--property", prop]
    return argv + (["--seed", str(seed)] if seed else [])


def replay_command(model: str, prop: str, chain_file: str, plugins=(), seed: int = 0) -> str:
    """:func:`replay_argv` as a shell runs it."""
    return shlex.join(replay_argv(model, prop, chain_file, plugins, seed))


def replay_hint(model: str, prop: str, family: str, plugins=(), seed: int = 0,
                rerun=None) -> str:
    """How to replay a counterexample whose chain file was not written: which option writes
    it (added to this run, or to the ``rerun`` command line that measures the same cell), under
    what name, and the command that then replays it."""
    name = counterexample_file(model, prop, family)
    how = (f"run {shlex.join([*rerun, '--save-counterexamples', 'DIR'])} to write"
           if rerun else "add --save-counterexamples DIR to write")
    return (f"{how} this geometry to DIR/{name}, then run "
            + replay_command(model, prop, f"DIR/{name}", plugins, seed))


def set_replay(geometry: dict, model: str, prop: str, family: str, *, chain_file=None,
               plugins=(), seed: int = 0, rerun=None) -> None:
    """Fill a counterexample's ``replay`` (the command, or None without a chain file),
    ``replay_argv`` (the same as a list) and ``replay_hint`` (how to get the chain file;
    ``rerun`` as :func:`replay_hint`)."""
    if chain_file is None:
        geometry.update(replay=None, replay_argv=None,
                        replay_hint=replay_hint(model, prop, family, plugins, seed, rerun))
        return
    geometry.update(chain_file=str(chain_file),
                    replay=replay_command(model, prop, chain_file, plugins, seed),
                    replay_argv=replay_argv(model, prop, chain_file, plugins, seed),
                    replay_hint=None)


def counterexample_geometry(model: str, prop: str, case, m: Measurement, shrunk: bool,
                            family: str) -> dict:
    """Everything needed to reproduce a failing geometry: its chain file, the tool's
    orientation, the measurement (whose details hold the failing parameter values) and the
    command replaying it (on the chain file, written by ``--save-counterexamples DIR``)."""
    tool = np.asarray(case.chain.tool, dtype=float)
    rotvec = vector_from_rotation(tool[:3, :3])
    return {
        "kind": "minimal" if shrunk else "worst",
        "case": case.description,
        "case_details": case.details,
        "chain": json.loads(chain_to_json(case.chain)),
        "tool_orientation": {"rotation": tool[:3, :3].tolist(),
                             "rotation_vector_rad": rotvec.tolist(),
                             "angle_rad": float(math.hypot(*rotvec))},
        "measurement": m.to_dict(),
        "parameters": m.details.get("parameters"),
        "replay": None,
        "replay_argv": None,
        "replay_hint": replay_hint(model, prop, family),
    }
