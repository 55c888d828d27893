"""A sweep on a Dask LocalCluster gives the same report as the same sweep in process."""

import io
import json

import pytest
from kinmodels.conformance.conform import ConformRequest, conform
from rich.console import Console

distributed = pytest.importorskip("distributed")


def _request(path, **settings):
    # a cell per model, one per Dask worker: poe's holds, mdh's fails (1 of 2 special
    # geometries), so a shrunk counterexample travels back too
    return ConformRequest(targets=["poe", "mdh"], samples=2, families=["special"],
                          properties=["completeness"], json_path=str(path),
                          argv=["kinmodels", "conform", "poe", "mdh"], **settings)


# Hypothesis (6.155) gives each new thread its own Random and warns, from its own code, that
# the thread-local it registers could be collected: the Dask workers' threads are new threads.
# No draw of a cell depends on that Random (each cell's search is seeded, cells.cell_seed),
# which the equal reports below show.
@pytest.mark.filterwarnings(
    "ignore:It looks like `register_random`:hypothesis.errors.HypothesisWarning")
def test_a_dask_sweep_gives_the_same_report(tmp_path):
    quiet = Console(file=io.StringIO())
    assert conform(_request(tmp_path / "local.json"), quiet) == 0
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=False,
                                  dashboard_address=None) as cluster:
        code = conform(_request(tmp_path / "dask.json", scheduler=cluster.scheduler_address),
                       quiet)
    assert code == 0
    local, remote = (json.loads((tmp_path / f"{k}.json").read_text()) for k in ("local", "dask"))
    # the same report, but for the date the provenance states (the runs are seconds apart)
    dates = [doc["provenance"].pop("date") for doc in (local, remote)]
    assert all(d.endswith("Z") for d in dates)
    assert remote == local
    assert [len(m["cells"]) for m in remote["models"]] == [1, 1]
    assert any(c["counterexample"] for m in remote["models"] for c in m["cells"])


def test_an_unreachable_scheduler_is_an_error_naming_it(tmp_path, monkeypatch):
    from kinmodels.conformance import pool

    monkeypatch.setattr(pool, "SCHEDULER_TIMEOUT", 0.2)  # port 1 refuses at once: no wait
    with pytest.raises(pool.SchedulerError, match="cannot reach a Dask scheduler"):
        conform(_request(tmp_path / "r.json", scheduler="tcp://127.0.0.1:1"),
                Console(file=io.StringIO()))
    assert not (tmp_path / "r.json").exists()
