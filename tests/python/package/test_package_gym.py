"""coreg.gym.RateControlEnv: the Gymnasium contract, seeding, and the
co-regulation law reproduced through the rate-reference action."""

import numpy as np
import pytest

gymnasium = pytest.importorskip("gymnasium")

import coreg  # noqa: E402
import coreg.gym  # noqa: E402
from gymnasium.utils.env_checker import check_env  # noqa: E402


@pytest.mark.parametrize("mode", ["rate", "rate_ref"])
def test_passes_check_env(mode):
    env = coreg.gym.RateControlEnv("square", mode=mode, options={"duration": 1.0})
    check_env(env, skip_render_check=True)


def test_registered_id_makes_the_env():
    env = gymnasium.make("coreg/RateControl-v0", mission="hover", options={"duration": 0.5})
    obs, info = env.reset(seed=0)
    assert obs.shape == (13,)
    env.close()


def test_seeded_reset_repeats_a_turbulent_episode():
    def episode(seed):
        env = coreg.gym.RateControlEnv(
            "square", disturbance={"turbulence": "moderate"}, options={"duration": 1.0}
        )
        obs, _ = env.reset(seed=seed)
        total, done = 0.0, False
        while not done:
            obs, r, done, trunc, info = env.step(np.array([100.0], dtype=np.float32))
            total += r
        return total, obs

    a, b, c = episode(3), episode(3), episode(4)
    assert a[0] == b[0] and np.array_equal(a[1], b[1])
    assert a[0] != c[0]


def test_a_fixed_rate_action_holds_that_rate_and_costs_its_executions():
    env = coreg.gym.RateControlEnv("square", options={"duration": 2.0}, compute_weight=1.0,
                                   error_weight=0.0)
    env.reset(seed=0)
    total, done, info = 0.0, False, {}
    while not done:
        obs, r, done, _, info = env.step(np.array([50.0], dtype=np.float32))
        total += r
        assert obs[12] == pytest.approx(50.0)
    assert info["executions"] == 100
    assert total == pytest.approx(-100.0)


def test_rate_ref_mode_at_the_params_reference_is_coreg_fly():
    """A constant rate-reference action is the thesis's co-regulation law:
    as many control executions as `coreg fly --controller coreg`."""
    f = coreg.fly("square", controller="coreg", rate_ref=100, duration=5.0)
    env = coreg.gym.RateControlEnv("square", mode="rate_ref", rate_ref=100,
                                   options={"duration": 5.0})
    env.reset(seed=0)
    done, info = False, {}
    while not done:
        _, _, done, _, info = env.step(np.array([100.0], dtype=np.float32))
    assert info["executions"] == f.json["control_task"]["executions"]
