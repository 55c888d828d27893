"""Cells measured in worker processes: a fork per cell, or Dask distributed.

The process that decides the gate never runs model code while measuring: each cell runs in a
child forked from it (inheriting the loaded registry, so nothing is imported twice), which
sends back its :class:`~kinmodels.conformance.results.CellResult` as a record. A child that
exits (``os._exit``, ``sys.exit``), is killed or dies is charged to its cell as crashed with
the reason; a check the child's alarm cannot stop is ended by killing the child, charged as
timed out. Cells start longest first, so that the last to finish is a short one.

With a Dask scheduler each cell is a task; the Dask worker measures it the same way, in a
child it forks, so a crash or hang stays charged to its cell there too.
"""

from __future__ import annotations

import gc
import mmap
import os
import pickle
import select
import shutil
import signal
import struct
import tempfile
import time
from dataclasses import dataclass, replace

from kinmodels.errors import KinmodelsError, SchedulerError

from . import cells, partner_memo, sample
from .results import PROPERTIES, CellResult

#: Seconds past the check time limit after which a child whose alarm did not stop its check
#: is killed: time for the alarm's exception to unwind and the record to be sent.
KILL_GRACE = 5.0
#: How often the pool looks at its children (s): the progress bar's refresh period too.
POLL_PERIOD = 0.2


@dataclass(frozen=True)
class CellTask:
    model: str
    property: str
    family: str
    cost: float = 1.0  # relative, for the order only


def available_cores() -> int:
    """Cores this process may run on."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # not Linux
        return os.cpu_count() or 1


def cell_cost(model, prop: str, family: str, options: cells.Options) -> float:
    """Relative run time of a cell, for starting the longest first. Measured on the built-in
    models (worker seconds at the defaults, a proportionality cell of drawn geometries ~0.8 s):
    equivalence maps through every other model, whose own side is shared between the cells
    of a run (:mod:`~kinmodels.conformance.partner_memo`); catalogue robots have six joints
    where the drawn families average fewer; a joint-error model's check is a Jacobian over its
    many coefficients, exact like a convention's, so that only its catalogue cell (every
    joint corrected: ~150 coefficients, some 2.5 s for ``mdh+poly2``) stands out."""
    try:
        if prop in cells.inapplicable_properties(model):
            return 0.0  # answered at once
    except KinmodelsError:  # the model's failure (its plugin boundary): its worker will say
        pass
    cost = {"completeness": 0.5, "equivalence": 1.0 + 0.03 * len(options.others),
            "proportionality": 1.0}[prop]
    if family == "catalogue":
        cost *= 3.0 if cells.is_joint_error_model(model) else 1.5
    return cost


def plan_cells(registry, names, options: cells.Options, properties=PROPERTIES) -> list[CellTask]:
    """Every (model, property, family) cell of the run, longest first (ties: as named)."""
    tasks = [CellTask(n, p, f, cell_cost(registry.model(n), p, f, options))
             for n in names for p in properties for f in options.families]
    order = {t: k for k, t in enumerate(tasks)}
    return sorted(tasks, key=lambda t: (-t.cost, order[t]))


def _crash_reason(status: int) -> str:
    code = os.waitstatus_to_exitcode(status)
    if code < 0:
        try:
            name = signal.Signals(-code).name
        except ValueError:
            name = f"signal {-code}"
        return f"the worker measuring it was killed by {name}"
    return f"the worker measuring it exited with code {code} before reporting"


def _single_threaded_blas() -> None:
    """The workers are the parallelism: a BLAS thread pool in each would put more threads
    than cores on the machine (and OpenBLAS's threads spin while they wait)."""
    try:
        from threadpoolctl import threadpool_limits
    except ImportError:  # pragma: no cover - a dependency
        return
    threadpool_limits(limits=1)


def _measure_in_child(task: CellTask, registry, options, out_fd: int, clock: mmap.mmap):
    """The child's work: measure, send the record, exit without running anything else."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C is the parent's to handle
    signal.signal(signal.SIGTERM, signal.SIG_DFL)  # not the parent's clean-up handler
    devnull = os.open(os.devnull, os.O_WRONLY)
    os.dup2(devnull, 1)  # a plugin printing must not garble the parent's terminal
    cells.check_clock = lambda t: clock.__setitem__(slice(0, 8), struct.pack("d", t))
    partner_memo.on_running = lambda name: _write_partner(clock, name)
    _single_threaded_blas()
    try:
        record = measure_task(task, registry, options)
    except BaseException as exc:  # noqa: BLE001 - SystemExit, KeyboardInterrupt from a plugin
        record = CellResult.crashed(task.model, task.property, task.family,
                                    f"{task.model} raised {type(exc).__name__}"
                                    f"{'(' + str(exc) + ')' if str(exc) else ''}")
    try:
        data = pickle.dumps(record.to_dict())
    except Exception as exc:  # noqa: BLE001 - e.g. a plugin's object in the details
        data = pickle.dumps(CellResult.harness_error(
            task.model, task.property, task.family,
            f"harness error: the cell's record cannot be sent ({type(exc).__name__}: {exc})"
        ).to_dict())
    view = memoryview(data)
    while view:
        view = view[os.write(out_fd, view):]


def measure_task(task: CellTask, registry, options) -> CellResult:
    """Measure one cell in this process."""
    try:
        model = registry.model(task.model)
    except KinmodelsError as exc:
        return CellResult.crashed(task.model, task.property, task.family, str(exc))
    return cells.measure_cell(model, task.property, task.family, options, registry)


#: Bytes of the shared page that carry the running partner's name (UTF-8, cut): a model
#: name is short (a longer one is shown cut, with its start).
PARTNER_NAME_BYTES = 248


def _write_partner(clock: mmap.mmap, name: str | None) -> None:
    data = (name or "").encode("utf-8", "replace")[:PARTNER_NAME_BYTES]
    clock[8:8 + PARTNER_NAME_BYTES] = data.ljust(PARTNER_NAME_BYTES, b"\0")


class _Child:
    def __init__(self, task, registry, options):
        self.task = task
        # the check's start time (a double), then the partner model whose code runs
        self.clock = mmap.mmap(-1, 8 + PARTNER_NAME_BYTES)
        read_fd, write_fd = os.pipe()
        pid = os.fork()
        if pid == 0:  # the child
            try:
                os.close(read_fd)
                _measure_in_child(task, registry, options, write_fd, self.clock)
            finally:
                os._exit(0)
        os.close(write_fd)
        self.started = time.monotonic()
        self.pid, self.fd, self.data = pid, read_fd, bytearray()
        self.killed_for = None
        self.killed_partner = None  # the partner whose code ran when it was killed

    def check_started(self) -> float:
        return struct.unpack("d", self.clock[:8])[0]

    def partner(self) -> str | None:
        """The partner model whose code the child was running, if any."""
        name = self.clock[8:8 + PARTNER_NAME_BYTES].rstrip(b"\0")
        return name.decode("utf-8", "replace") or None

    def read(self) -> bool:
        """Reads what the child sent; True at end of file."""
        chunk = os.read(self.fd, 1 << 16)
        self.data += chunk
        return not chunk

    def finish(self) -> CellResult:
        os.close(self.fd)
        _, status = os.waitpid(self.pid, 0)
        partner = self.partner()
        self.clock.close()
        t = self.task
        if self.killed_for:
            if self.killed_partner:
                return CellResult.partner_failed(t.model, t.property, t.family, self.killed_for)
            return CellResult.crashed(t.model, t.property, t.family, self.killed_for)
        try:
            return CellResult.from_dict(pickle.loads(bytes(self.data)))
        except Exception:  # noqa: BLE001 - nothing, or a partial record: the child died
            where = (f" in partner model {partner!r}'s code" if partner and partner != t.model
                     else "")
            record = CellResult.partner_failed if where else CellResult.crashed
            return record(t.model, t.property, t.family,
                          f"crashed{where}: {_crash_reason(status)}")

    def kill(self, reason: str | None = None, partner: str | None = None) -> None:
        """Kill the child; ``reason`` is its cell's error, ``partner`` the partner model whose
        code it was running (then no verdict on its own model)."""
        self.killed_for = reason
        self.killed_partner = partner if partner != self.task.model else None
        try:
            os.kill(self.pid, signal.SIGKILL)
        except ProcessLookupError:
            pass


def run_local(tasks, registry, options: cells.Options, *, workers: int, on_done=None,
              on_poll=None, seconds: dict | None = None) -> list[CellResult]:
    """Measure ``tasks`` in at most ``workers`` forked children at a time; ``on_done(record)``
    after each cell, ``on_poll()`` every :data:`POLL_PERIOD` seconds; each cell's wall time
    into ``seconds`` (by cell key) if given."""
    if not hasattr(os, "fork"):  # Windows: no fork; measured here, without the isolation
        records = []
        for t in tasks:
            records.append(measure_task(t, registry, options))
            if on_done:
                on_done(records[-1])
        return records
    pending = list(tasks)
    running: dict[int, _Child] = {}
    results: dict[CellTask, CellResult] = {}
    limit = options.check_timeout
    # the loaded registry is shared with the children copy-on-write; a garbage collection in
    # a child would touch (and so copy) every page of it: frozen objects are not scanned
    sample.warm_up()  # Hypothesis's own set-up (no model code): once, not in every child
    gc.freeze()
    # the children share what is the same in every model's cells, through files (with one
    # model there is nothing to share: each cell's geometries are its own)
    shared = len({t.model for t in tasks}) > 1
    previous_term = _clean_up_on_sigterm()  # before the folder exists: none is left behind
    memo_dir, previous_memo = None, partner_memo.memo
    try:
        memo_dir = tempfile.mkdtemp(prefix="kinmodels-partners-") if shared else None
        partner_memo.share_through(memo_dir, enabled=shared)
        while pending or running:
            if _TERMINATED:
                _TERMINATED.clear()
                raise Terminated
            while pending and len(running) < max(1, workers):
                child = _Child(pending.pop(0), registry, options)
                running[child.fd] = child
            ready, _, _ = select.select(list(running), [], [], POLL_PERIOD)
            for fd in ready:
                child = running[fd]
                if child.read():
                    del running[fd]
                    record = child.finish()
                    results[child.task] = record
                    if seconds is not None:
                        seconds[record.key] = time.monotonic() - child.started
                    if on_done:
                        on_done(record)
            now = time.monotonic()
            for child in running.values():
                started = child.check_started()
                if limit is not None and started and now - started > limit + KILL_GRACE \
                        and not child.killed_for:
                    partner = child.partner()
                    whose = cells.running_code(child.task.model, partner)
                    child.kill(f"timed out: {whose} ran longer than {limit:g} s and did not "
                               "stop; its worker was killed", partner=partner)
            if on_poll:
                on_poll()
    finally:
        for child in running.values():  # interrupted: leave no child behind
            child.kill()
            os.close(child.fd)
            os.waitpid(child.pid, 0)
        gc.unfreeze()
        partner_memo.memo = previous_memo
        if memo_dir:
            shutil.rmtree(memo_dir, ignore_errors=True)
        if previous_term is not None:
            signal.signal(signal.SIGTERM, previous_term)
    return [results[t] for t in tasks]


class Terminated(KeyboardInterrupt):
    """SIGTERM (``kill``, a CI runner's cancel) during a run: raised like Ctrl-C by the
    scheduling loop (within a poll period), so that the children are killed and the shared
    folder removed on the way out (the signal's default action ends the process at once,
    leaving both behind)."""


#: Set by the SIGTERM handler, read by the scheduling loop: raising from the handler itself
#: could land in code that ignores exceptions (a logging lock's release, a __del__), and the
#: run would go on.
_TERMINATED = []


def _raise_terminated(signum, frame):
    _TERMINATED.append(signum)


def _clean_up_on_sigterm():
    """Make SIGTERM raise :class:`Terminated` (main thread only, where Python runs signal
    handlers); the previous handler, to restore, or ``None`` where none was set."""
    import threading

    if threading.current_thread() is not threading.main_thread():
        return None
    _TERMINATED.clear()
    return signal.signal(signal.SIGTERM, _raise_terminated)


# ------------------------------------------------------------------------------- Dask
#: Seconds to wait for the Dask scheduler to answer before the run is refused.
SCHEDULER_TIMEOUT = 10


_REMOTE: dict = {}  # setup -> (registry, options), per Dask worker process


def _remote_context(plugins: tuple, options: cells.Options):
    key = (plugins, pickle.dumps(options))
    if key not in _REMOTE:
        from kinmodels.model.registry import load_registry

        registry = load_registry(extra=list(plugins), strict=False)
        _REMOTE[key] = (registry, replace(options,
                                          others=cells.equivalence_partners(registry.models)))
    return _REMOTE[key]


def measure_remote(task: CellTask, plugins: tuple, options: cells.Options) -> dict:
    """A Dask task: one cell, measured in a child of the Dask worker; returns its record."""
    registry, options = _remote_context(plugins, options)
    (record,) = run_local([task], registry, options, workers=1)
    return record.to_dict()


def run_dask(tasks, address: str, plugins, options: cells.Options, *, on_done=None
             ) -> list[CellResult]:
    """Measure ``tasks`` on the Dask cluster whose scheduler is at ``address``."""
    from distributed import Client, as_completed

    bare = replace(options, others={})  # models travel as names: the workers load them
    results = {}
    try:
        client = Client(address, timeout=SCHEDULER_TIMEOUT)
    except (OSError, TimeoutError) as exc:
        raise SchedulerError(f"--scheduler {address}: cannot reach a Dask scheduler there "
                             f"({type(exc).__name__}: {exc})") from None
    with client:
        futures = {client.submit(measure_remote, t, tuple(plugins), bare, pure=False,
                                 priority=t.cost): t for t in tasks}
        for future in as_completed(futures):
            t = futures[future]
            try:
                record = CellResult.from_dict(future.result())
            except Exception as exc:  # noqa: BLE001 - a lost worker, KilledWorker
                record = CellResult.crashed(t.model, t.property, t.family,
                                            f"crashed: the Dask task failed: "
                                            f"{type(exc).__name__}: {exc}")
            results[t] = record
            if on_done:
                on_done(record)
    return [results[t] for t in tasks]
