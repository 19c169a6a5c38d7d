"""The sweep runs through any concurrent.futures.Executor: here a local, in-process Dask
cluster (the same code path as `indentdem run --dask ADDRESS`)."""

from __future__ import annotations

import csv

import pytest

from indentdem.config import load_config
from indentdem.study import Study

distributed = pytest.importorskip("distributed")


def test_a_dask_cluster_gives_the_same_summary_as_a_process_pool(tmp_path):
    cfg = load_config("smoke")
    local = Study.create(cfg, tmp_path / "local")
    local.run(jobs=1, threads=1, log=lambda m: None)
    with distributed.Client(processes=False, n_workers=1, threads_per_worker=2, dashboard_address=None) as client:
        remote = Study.create(cfg, tmp_path / "dask")
        remote.run(executor=client.get_executor(), threads=1, log=lambda m: None)

    def rows(s: Study):
        with open(s.out / "summary.csv") as f:
            return [{k: v for k, v in r.items() if k != "wall_s"} for r in csv.DictReader(f)]

    assert rows(local) == rows(remote)
