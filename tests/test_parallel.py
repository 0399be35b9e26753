"""Episodes spread over processes or Ray give the same records as one process."""

from __future__ import annotations

import pytest

from leaderboard.runner import backends as parallel
from leaderboard.runner.evaluate import evaluate_named


def test_split_covers_the_seeds_in_order():
    """Fails if chunking loses, repeats or reorders seeds, or makes unbalanced chunks."""
    chunks = parallel.split("dslpid", "land_calm", list(range(10, 27)), 4)
    assert [s for c in chunks for s in c.seeds] == list(range(10, 27))
    assert {len(c.seeds) for c in chunks} <= {4, 5}
    assert len(parallel.split("dslpid", "land_calm", [1, 2], 8)) == 2


def test_two_local_workers_give_the_same_result():
    """Fails if the records or the summary depend on the number of worker processes."""
    one = evaluate_named("dslpid", "land_moderate", 6, seed=3, progress=False)
    two = evaluate_named("dslpid", "land_moderate", 6, seed=3, progress=False, workers=2)
    assert one == two
    assert [r["seed"] for r in two["records"]] == list(range(3, 9))


def test_vector_backend_gives_the_same_result():
    """Fails if pooling chunks into batched worlds changes a record or their order."""
    one = evaluate_named("dslpid", "land_strong", 7, seed=11, progress=False)
    chunks = parallel.split("dslpid", "land_strong", list(range(11, 18)), 3)
    parts = parallel.run_chunks(chunks, backend="vector", worlds=4, threads=2)
    assert [r for p in parts for r in p] == one["records"]


def test_vector_groups_over_two_workers_give_the_same_result():
    """Fails if spreading the batched groups of several tasks over two worker processes
    changes a record or puts one in the wrong chunk.
    """
    chunks = [
        c
        for i, t in enumerate(("land_calm", "land_extreme_drift"))
        for c in parallel.split(
            "dslpid",
            t,
            list(range(40 + i, 45 + i)),
            2,
            task_kwargs={"airframe": 3} if "drift" in t else None,
        )
    ]
    local = parallel.run_chunks(chunks)
    assert parallel.run_chunks(chunks, backend="vector", worlds=3, workers=2) == local


def test_bad_backend_and_worker_count():
    """Fails if a bad backend or a worker count below 1 is accepted."""
    with pytest.raises(ValueError, match="unknown backend"):
        parallel.run_chunks([], backend="mpi")
    with pytest.raises(ValueError, match="at least 1"):
        parallel.run_chunks([], workers=0)


def test_ray_backend_gives_the_same_result():
    """Fails if a local Ray instance (started and stopped by the test) gives other records
    than the local run.
    """
    import ray  # the 'cluster' extra, installed by make (a missing Ray fails this test)

    local = evaluate_named("dslpid", "land_light", 4, seed=0, progress=False)
    ray.init(num_cpus=2, include_dashboard=False, logging_level="WARNING", log_to_driver=False)
    try:
        remote = evaluate_named(
            "dslpid", "land_light", 4, seed=0, progress=False, workers=2, backend="ray"
        )
    finally:
        ray.shutdown()
    assert remote == local


def test_ray_backend_with_batched_worlds_gives_the_same_result():
    """Fails if Ray tasks that each fly a batched group (--backend ray --worlds 3) give other
    records than one environment at a time, or lose or reorder a chunk (two tasks, one with a
    drifting airframe, cut into several parts).
    """
    import ray

    chunks = [
        c
        for i, t in enumerate(("land_light", "land_moderate_drift"))
        for c in parallel.split(
            "dslpid",
            t,
            list(range(20 + i, 27 + i)),
            3,
            task_kwargs={"airframe": 2} if "drift" in t else None,
        )
    ]
    assert len(parallel.task_parts(chunks, 3)) > 2
    local = parallel.run_chunks(chunks)
    ray.init(num_cpus=2, include_dashboard=False, logging_level="WARNING", log_to_driver=False)
    try:
        remote = parallel.run_chunks(chunks, backend="ray", worlds=3)
    finally:
        ray.shutdown()
    assert remote == local


def _free_loopback_port() -> int:
    import socket

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_unreachable_ray_address_fails_within_the_timeout():
    """Fails if a Ray address with nothing listening (a loopback port, 2 s timeout) is not a
    BackendError naming the address, raised by the ray backend before ray.init (which retries
    such an address for over a minute).
    """
    import ray

    address = f"127.0.0.1:{_free_loopback_port()}"
    with pytest.raises(parallel.BackendError, match=f"{address}: cannot connect"):
        parallel.check_ray_address(address, timeout_s=2.0)
    assert not ray.is_initialized()
    chunks = parallel.split("dslpid", "land_calm", [0], 1)
    with pytest.raises(parallel.BackendError, match=address):
        parallel.run_chunks(chunks, backend="ray", address=address)
    assert not ray.is_initialized()


@pytest.mark.parametrize("address", ["head", "head:", "head:port", ":6379", "1.2.3.4:70000"])
def test_malformed_ray_address_is_refused(address):
    """Fails if an address without a usable HOST:PORT reaches ray.init (nothing is contacted:
    the address is refused before any connection).
    """
    with pytest.raises(parallel.BackendError, match="expected HOST:PORT"):
        parallel.check_ray_address(address, timeout_s=0.1)
