"""The Monte Carlo example on a Dask LocalCluster with two worker processes
equals the single-process run, exactly."""

import importlib.util
import pathlib

import numpy as np
import pandas as pd
import pytest

import pelv

distributed = pytest.importorskip("dask.distributed")

EXAMPLE = pathlib.Path(__file__).resolve().parents[1] / "examples" / "monte_carlo_dask.py"


def load_example():
    spec = importlib.util.spec_from_file_location("monte_carlo_dask", EXAMPLE)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_dask_equals_single_process():
    mc = load_example()
    n = 5 * pelv.CHUNK // 2  # 2.5 chunks: three partitions, the last one short
    cols = mc.samples(n, seed=7)
    with distributed.LocalCluster(
        n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None
    ) as cluster, distributed.Client(cluster) as client:
        got = mc.monte_carlo(client, mc.MODEL, cols, size=pelv.CHUNK)
        workers = len(client.scheduler_info()["workers"])
    one = pelv.load(mc.MODEL).sweep(cols, paired=True)
    assert workers == 2
    assert len(got) == n and (got["status"] == "solved").all()
    pd.testing.assert_frame_equal(got, one, check_exact=True)
    # The samples reached the solver: the columns are the drawn values (as
    # the CLI's CSV writes numbers: to 15 significant digits).
    assert np.allclose(got["biceps_strength"], cols["biceps_strength"], rtol=1e-14, atol=0)


def test_partition_must_be_whole_chunks():
    mc = load_example()
    with pytest.raises(ValueError):
        mc.partitions(mc.samples(10, seed=1), pelv.CHUNK + 1)
