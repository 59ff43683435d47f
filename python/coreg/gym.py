"""``coreg.gym.RateControlEnv`` (id ``coreg/RateControl-v0``): the agent
picks the controller's sampling rate, one control instant per step.

* **Action** (Box, shape (1,), Hz, within co-regulation's effective
  ``[rate_min, rate_max]`` of the params' ``[cyber]`` section): with
  ``mode="rate"`` (default) the sampling rate of the next hold itself, the
  DLQR gain for that period taken from the log-rate gain schedule; with
  ``mode="rate_ref"`` the rate reference ``x_c,ref`` of the thesis's
  co-regulation law (Chapter 4), whose cyber controller then moves the rate.
* **Observation** (Box, shape (13,)): the physical error state (position
  and velocity minus the reference's, attitude and Euler-angle rates), then
  the current sampling rate, Hz.
* **Reward** per step: ``-(error_weight * |p - p_ref|^2 * T_d +
  compute_weight)``, i.e. over an episode minus the weighted squared
  tracking error integrated in time (m^2 s, the CSE metric's integrand) and
  minus ``compute_weight`` per control-task execution. Defaults:
  ``error_weight = 1`` per m^2 s, ``compute_weight = 1e-4`` per execution,
  so that 1 kHz for 22 s (22 000 executions) costs 2.2, about what the
  square mission's tracking error costs at that rate. Losing control ends
  the episode with ``-lost_penalty`` (default 100).
* An episode is one flight of the mission (terminated at its stop time or
  on lost control). ``reset(seed=...)`` seeds the flight's random streams
  (turbulence, sensor noise) when ``options`` asks for any.
"""

from __future__ import annotations

from typing import Any, Mapping, Optional, Union

import gymnasium
import numpy as np
from gymnasium import spaces

import coreg
from coreg import _native
from coreg._options import disturbance_options, to_json

ENV_ID = "coreg/RateControl-v0"


class RateControlEnv(gymnasium.Env):
    """See the module's documentation."""

    metadata = {"render_modes": []}

    def __init__(
        self,
        mission: Union[str, coreg.Mission] = "square",
        *,
        mode: str = "rate",
        params: Optional[coreg.Params] = None,
        error_weight: float = 1.0,
        compute_weight: float = 1e-4,
        lost_penalty: float = 100.0,
        rate_ref: Optional[float] = None,
        disturbance: Optional[Mapping[str, Any]] = None,
        options: Optional[Mapping[str, Any]] = None,
    ) -> None:
        if mode not in ("rate", "rate_ref"):
            raise coreg.CoregError(f'mode {mode!r}: expected "rate" or "rate_ref"')
        self.mode = mode
        self.params = params if params is not None else coreg.Params.load()
        self.mission = mission if isinstance(mission, coreg.Mission) else coreg.Mission.load(mission)
        self.error_weight = float(error_weight)
        self.compute_weight = float(compute_weight)
        self.lost_penalty = float(lost_penalty)
        flags = {"controller": "coreg", "rate_ref": rate_ref, **dict(options or {})}
        flags.update(disturbance_options(disturbance))
        self._flags = flags
        self._stepper = self._new_stepper(None)
        lo, hi = self._stepper.rate_range
        self.action_space = spaces.Box(lo, hi, shape=(1,), dtype=np.float32)
        self.observation_space = spaces.Box(-np.inf, np.inf, shape=(13,), dtype=np.float32)

    def _new_stepper(self, seed: Optional[int]) -> _native.Stepper:
        flags = dict(self._flags)
        if seed is not None:
            flags["seed"] = seed
        return _native.Stepper(self.params, self.mission, to_json(flags), self.mode)

    def reset(
        self, *, seed: Optional[int] = None, options: Optional[dict] = None
    ) -> tuple[np.ndarray, dict]:
        super().reset(seed=seed)
        flight_seed = int(self.np_random.integers(0, 2**63 - 1))
        self._stepper = self._new_stepper(flight_seed)
        obs = np.asarray(self._stepper.observe(), dtype=np.float32)
        return obs, {"t": self._stepper.time, "flight_seed": flight_seed}

    def step(self, action: Any) -> tuple[np.ndarray, float, bool, bool, dict]:
        a = float(np.asarray(action, dtype=np.float64).reshape(-1)[0])
        obs, period, err, done, lost = self._stepper.step(a)
        reward = -(self.error_weight * err * period + self.compute_weight)
        if lost:
            reward -= self.lost_penalty
        info = {
            "t": self._stepper.time,
            "period": period,
            "position_error_sq": err,
            "executions": self._stepper.executions,
            "lost_control": lost,
        }
        return np.asarray(obs, dtype=np.float32), float(reward), bool(done), False, info


gymnasium.register(id=ENV_ID, entry_point="coreg.gym:RateControlEnv")
