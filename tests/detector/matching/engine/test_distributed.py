"""The engine's tiles on a local Dask cluster (loopback only) give the same MatchSet."""

from __future__ import annotations

import re

import numpy as np
import pytest

from fvvgraph.detector.matching.engine.dispatch import find_match_points_fast
from fvvgraph.detector.matching.matchpoints import find_match_points
from fvvgraph.errors import InputError

from ._clips import assert_same_matchset, walk

distributed = pytest.importorskip("distributed")


def test_local_cluster_gives_identical_results(rng: np.random.Generator) -> None:
    clips = [walk(rng, 300, "a"), walk(rng, 200, "b", missing=0.1)]
    direct = find_match_points(clips, "default", threshold="q0.1")
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=False,
                                  protocol="tcp", host="127.0.0.1", scheduler_port=0,
                                  dashboard_address=None) as cluster:
        with distributed.Client(cluster) as client:
            by_client = find_match_points_fast(clips, "default", threshold="q0.1",
                                               scheduler=client)
        by_address = find_match_points_fast(clips, "default", threshold="q0.1",
                                            scheduler=cluster.scheduler_address)
    assert_same_matchset(direct, by_client)
    assert_same_matchset(by_client, by_address)


@pytest.mark.slow  # waits for the connection to time out
def test_unreachable_scheduler_is_an_input_error(rng: np.random.Generator) -> None:
    message = re.escape("scheduler 'tcp://127.0.0.1:9': cannot connect")
    with pytest.raises(InputError, match=message):
        find_match_points_fast([walk(rng, 20, "a")], scheduler="tcp://127.0.0.1:9")
