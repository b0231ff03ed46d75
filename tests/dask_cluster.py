"""A Dask cluster for the tests, started the way the command line starts
its own (``rsdac_drake.study.campaign.start_client``: worker processes of
one thread each, listening on 127.0.0.1 only), with every wait bounded."""

import contextlib

START_TIMEOUT = 60.0  # s for the workers to come up
CLOSE_TIMEOUT = 30.0  # s each to close the client and the cluster


@contextlib.contextmanager
def local_client(workers: int):
    """A ``dask.distributed.Client`` on a new LocalCluster of ``workers``
    processes; both are closed on leaving the block."""
    from rsdac_drake.study.campaign import start_client
    client, cluster = start_client(workers)
    try:
        client.wait_for_workers(workers, timeout=START_TIMEOUT)
        yield client
    finally:
        client.close(timeout=CLOSE_TIMEOUT)
        cluster.close(timeout=CLOSE_TIMEOUT)
