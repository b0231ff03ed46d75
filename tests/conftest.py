"""Shared fixtures: the four shipped plants, loaded once per session."""

import pytest

from rsdac_drake.robots import ROBOTS, get_robot, load_plant

KINDS = ("nominal", "true")


@pytest.fixture(scope="session")
def plants():
    """{(robot name, "nominal" | "true"): finalized MultibodyPlant}.

    Tests must not change these plants (they are shared); create contexts of
    your own.
    """
    return {(name, kind): load_plant(getattr(get_robot(name), f"{kind}_url"))
            for name in ROBOTS for kind in KINDS}
