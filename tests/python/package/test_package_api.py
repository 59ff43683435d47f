"""coreg.fly and friends: shapes, errors, and the command line's numbers."""

import numpy as np
import pytest

import coreg
from .coreg_cli import cli_fly


def test_params_and_mission_load():
    p = coreg.Params.load()
    assert "hummingbird" in str(p.path)
    m = coreg.Mission.load("missions/square.toml")
    assert m.name == "square"
    assert m.duration == pytest.approx(22.0)
    assert len(m.waypoints) == 5
    assert coreg.Mission.load("square").text == m.text
    back = coreg.Params.from_toml(p.to_toml())
    assert back.to_json() == p.to_json()


def test_mission_from_dict_flies_as_the_file():
    d = {
        "name": "line",
        "start": [0.0, 0.0, 0.0],
        "leg_time": 3.0,
        "waypoint": [{"position": [0.0, 0.0, 1.0]}, {"position": [1.0, 0.0, 1.0]}],
    }
    m = coreg.Mission.from_dict(d)
    assert m.name == "line" and m.duration == pytest.approx(6.0)
    f = coreg.fly(m, rate=100)
    g = coreg.fly(coreg.Mission.from_toml(m.text), rate=100)
    assert f.metrics == g.metrics


def test_flight_arrays_on_the_1ms_grid():
    f = coreg.fly("square", controller="coreg", rate_ref=100, duration=2.0)
    n = len(f.t)
    assert n == 2001
    assert np.allclose(np.diff(f.t), 1e-3)
    assert f.state.shape == (n, 12)
    assert f.inputs.shape == (n, 4)
    assert f.rotor_thrusts.shape == (n, 4)
    assert f.rate_hz.shape == (n,)
    assert f.state.dtype == np.float64
    assert f.completed and f.outcome == {"status": "completed"}
    assert set(f.metrics) == {"CSE", "MSE", "CE", "TE", "PSE", "CR", "PWR", "MXP"}
    # Co-regulation moves the rate within its range.
    assert f.rate_hz.min() >= 1.0 and f.rate_hz.max() <= 1000.0
    # Final state of the grid is the JSON's final state.
    assert np.allclose(f.state[-1], f.json["final_state"])


@pytest.mark.parametrize(
    "kwargs, flags",
    [
        ({}, []),
        ({"rate": 50}, ["--rate", "50"]),
        (
            {"controller": "coreg", "rate_ref": 120, "gain_source": "fprb"},
            ["--controller", "coreg", "--rate-ref", "120", "--gain-source", "fprb"],
        ),
        ({"rate": 200, "saturation": "channel"}, ["--rate", "200", "--saturation", "channel"]),
        (
            {"reference": "trajectory", "controller": "coreg"},
            ["--reference", "trajectory", "--controller", "coreg"],
        ),
        (
            {
                "rate": 100,
                "seed": 7,
                "disturbance": {"wind": [1.5, -0.5], "turbulence": "light",
                                "gusts": [[3.0, 0.0, 2.0, 0.0, 1.0]],
                                "kicks": [["force", 5.0, 0.2, 1.0, 0.0, 0.0]]},
            },
            ["--rate", "100", "--seed", "7", "--wind", "1.5,-0.5", "--turbulence", "light",
             "--gust", "3.0,0.0,2.0,0.0,1.0", "--kick", "force,5.0,0.2,1.0,0.0,0.0"],
        ),
        (
            {"controller": "coreg", "seed": 3, "noise": "arma"},
            ["--controller", "coreg", "--seed", "3", "--sensors", "mocap", "--noise", "arma"],
        ),
    ],
)
def test_metrics_equal_the_cli(tmp_path, kwargs, flags):
    f = coreg.fly("missions/square.toml", **kwargs)
    cli = cli_fly(tmp_path, "missions/square.toml", *flags)
    assert f.metrics == cli["metrics"]
    assert f.outcome == cli["outcome"]
    assert f.json["settings"] == cli["settings"]
    assert f.json["final_state"] == cli["final_state"]
    assert f.json["counters"] == cli["counters"]


@pytest.mark.parametrize(
    "kwargs, message",
    [
        ({"rate": 5000}, "--rate 5000: the sampling rate must lie in [1, 1000] Hz"),
        ({"controller": "coreg", "rate_ref": 1e6}, "--rate-ref 1000000: must lie in"),
        ({"pseudo": True}, "--pseudo needs --reference trajectory"),
        ({"noise": "gaussian", "sensors": "ideal"}, "--noise needs --sensors mocap"),
        ({"disturbance": {"wind": [1.0]}}, '--wind "1.0": expected 2 to 3 finite numbers'),
        ({"controller": "pid"}, 'controller "pid": expected "dlqr" or "coreg"'),
        ({"disturbance": {"rain": 1}}, "disturbance: unknown keys ['rain']"),
    ],
)
def test_errors_carry_the_cli_message(kwargs, message):
    with pytest.raises(coreg.CoregError) as e:
        coreg.fly("square", **kwargs)
    assert message in str(e.value)
    assert isinstance(e.value, ValueError)


def test_file_errors():
    with pytest.raises(coreg.CoregError, match="nowhere.toml"):
        coreg.Mission.load("missions/nowhere.toml")
    with pytest.raises(coreg.CoregError, match="waypoint"):
        coreg.Mission.from_dict({"name": "x", "start": [0, 0, 0], "leg_time": 1.0})
    with pytest.raises(coreg.CoregError):
        coreg.Params.load("params/nowhere.toml")


def test_the_gil_is_released_during_a_flight():
    """Two flights on two threads overlap: each thread's flight starts
    before the other's ends."""
    import threading
    import time

    spans = []

    def one():
        t0 = time.perf_counter()
        coreg.fly("square", rate=1000)
        spans.append((t0, time.perf_counter()))

    ts = [threading.Thread(target=one) for _ in range(2)]
    for t in ts:
        t.start()
    # While the flights run, this thread keeps getting the interpreter.
    ticks = 0
    while any(t.is_alive() for t in ts):
        ticks += 1
        time.sleep(0.001)
    for t in ts:
        t.join()
    (a0, a1), (b0, b1) = spans
    assert a0 < b1 and b0 < a1
    assert ticks > 5
