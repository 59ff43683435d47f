"""Fixtures of the Python package's tests: the release binary (for the
command line's numbers), one Ray runtime per test module that asks for it."""

import pytest

from .coreg_cli import REPO


@pytest.fixture(autouse=True)
def _at_repo_root(monkeypatch):
    """Relative mission and params paths resolve as they do for the CLI."""
    monkeypatch.chdir(REPO)


@pytest.fixture(scope="module")
def ray_local():
    """One local Ray runtime (2 CPUs) for the module's tests."""
    ray = pytest.importorskip("ray")
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False, namespace="coreg-tests")
    yield ray
    ray.shutdown()
