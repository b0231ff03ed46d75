"""Shared fixtures: the four shipped plants, loaded once per session, and
one two-worker Dask cluster for the campaign and tune tests."""

import numpy as np
import pytest

from dask_cluster import local_client
from rsdac_drake.sim.robots import ROBOTS, get_robot, load_plant

KINDS = ("nominal", "true")


@pytest.fixture(scope="session")
def plants():
    """{(robot name, "nominal" | "true"): finalized MultibodyPlant}.

    Tests must not change these plants (they are shared); create contexts of
    your own.
    """
    return {(name, kind): load_plant(getattr(get_robot(name), f"{kind}_url"))
            for name in ROBOTS for kind in KINDS}


@pytest.fixture(scope="session")
def two_link(plants):
    """The shipped two-link nominal plant (shared: do not modify)."""
    return plants["two_link", "nominal"]


@pytest.fixture(scope="session")
def iiwa(plants):
    """The shipped iiwa 14 nominal plant (shared: do not modify)."""
    return plants["iiwa14", "nominal"]


@pytest.fixture(scope="session")
def g(plants):
    """|gravity| of the shipped models (9.81 m/s²)."""
    return float(np.linalg.norm(
        plants["two_link", "nominal"].gravity_field().gravity_vector()))


@pytest.fixture(scope="session")
def client2():
    """A Dask client on a LocalCluster of 2 worker processes on 127.0.0.1,
    started as the CLI starts its own, shared by every test of the session
    that asks for it and shut down at its end. Tests may kill a worker (the
    nanny restarts it) but must wait for both again before they return."""
    pytest.importorskip("dask.distributed")
    with local_client(2) as client:
        yield client
