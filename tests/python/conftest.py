"""Fixtures for the interop tests: start `coreg serve` on loopback with a
per-test instance number (distinct ports and sysid, so tests can run in
parallel) and a throw-away parameter state directory."""

import os
import subprocess
import time
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]


def coreg_binary() -> str:
    env = os.environ.get("COREG_BIN")
    if env:
        return env
    target = os.environ.get("CARGO_TARGET_DIR", str(REPO / "target"))
    return str(Path(target) / "release" / "coreg")


class Daemon:
    def __init__(self, instance: int, speed: float, state_dir: Path, extra=()):
        self.instance = instance
        self.sysid = 1 + instance
        self.gcs_port = 14550 + instance
        self.api_port = 14540 + instance
        self.state_dir = state_dir
        self.args = [
            coreg_binary(), "serve", "--instance", str(instance), "--speed", str(speed),
            "--state-dir", str(state_dir), "--verbose", *extra,
        ]
        self.proc = None
        self.log = state_dir / "serve.log"

    def start(self):
        self.state_dir.mkdir(parents=True, exist_ok=True)
        self._logf = open(self.log, "ab")
        self.proc = subprocess.Popen(self.args, stdout=self._logf, stderr=subprocess.STDOUT)
        time.sleep(0.3)
        assert self.proc.poll() is None, self.log.read_text()
        return self

    def stop(self):
        if self.proc and self.proc.poll() is None:
            self.proc.terminate()
            try:
                self.proc.wait(timeout=10)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait()
        self._logf.close()


@pytest.fixture
def serve(tmp_path, request):
    """Factory: serve(instance, speed) -> started Daemon, stopped at teardown."""
    started = []

    def make(instance: int, speed: float = 5.0, extra=()):
        d = Daemon(instance, speed, tmp_path / f"state{instance}", extra).start()
        started.append(d)
        return d

    yield make
    for d in started:
        d.stop()
        if request.node.rep_call.failed if hasattr(request.node, "rep_call") else False:
            print(d.log.read_text()[-4000:])


@pytest.hookimpl(tryfirst=True, hookwrapper=True)
def pytest_runtest_makereport(item, call):
    outcome = yield
    rep = outcome.get_result()
    setattr(item, "rep_" + rep.when, rep)
