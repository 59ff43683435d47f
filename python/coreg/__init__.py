"""coreg from Python: quadrotor flights with a co-regulated (rate-adaptive)
discrete LQR, flown by the same Rust code as the ``coreg`` command line.

>>> import coreg
>>> f = coreg.fly(coreg.Mission.load("square"), controller="coreg", rate_ref=100)
>>> f.metrics["CSE"], f.state.shape            # doctest: +SKIP

Also: :mod:`coreg.gym` (a Gymnasium environment where the agent picks the
sampling rate) and ``python -m coreg.sweep`` (sweeps on Ray, to Parquet).
"""

from __future__ import annotations

import json
import os
from typing import Any, Mapping, Optional, Sequence, Union

import numpy as np

from . import _native
from ._native import CoregError, Mission, Params
from ._options import disturbance_options, to_json

__all__ = ["CoregError", "Flight", "Mission", "Params", "fly"]
__version__: str = _native.__version__

PathLike = Union[str, "os.PathLike[str]"]


class Flight:
    """One flight: what ``coreg fly --json`` writes, and the samples on the
    uniform 1 ms grid as numpy arrays (read-only views of the native buffers).

    Attributes:
        json: the whole ``--json`` object (settings, vehicle, metrics, ...).
        metrics: ``{"CSE", "MSE", "CE", "TE", "PSE", "CR", "PWR", "MXP"}``.
        outcome: ``{"status": "completed"}`` or ``{"status": "lost_control",
            "time": s, "reason": text}``.
        label: the controller's label, e.g. ``dlqr@50Hz``.
        t: (n,) time, s.
        state: (n, 12) physical state, thesis order (x y z phi theta psi,
            their rates in the world frame / Euler rates).
        inputs: (n, 4) applied input U_p (thrust N, roll/pitch/yaw torques N m).
        rotor_thrusts: (n, 4) rotor thrusts, N.
        rate_hz: (n,) sampling rate of the hold containing each sample, Hz.
    """

    __slots__ = ("json", "t", "state", "inputs", "rotor_thrusts", "rate_hz")

    def __init__(self, json_text: str, buffers: Sequence[bytes]) -> None:
        self.json: dict[str, Any] = json.loads(json_text)
        t, state, inputs, thrusts, rate = (np.frombuffer(b, dtype="<f8") for b in buffers)
        self.t: np.ndarray = t
        self.state: np.ndarray = state.reshape(-1, 12)
        self.inputs: np.ndarray = inputs.reshape(-1, 4)
        self.rotor_thrusts: np.ndarray = thrusts.reshape(-1, 4)
        self.rate_hz: np.ndarray = rate

    @property
    def metrics(self) -> dict[str, float]:
        return self.json["metrics"]

    @property
    def outcome(self) -> dict[str, Any]:
        return self.json["outcome"]

    @property
    def completed(self) -> bool:
        """Whether the flight reached its stop time in control."""
        return self.json["outcome"]["status"] == "completed"

    @property
    def label(self) -> str:
        return self.json["label"]

    def __repr__(self) -> str:
        return f"Flight({self.label!r}, {self.outcome['status']}, {len(self.t)} samples)"


def _mission(m: Union[Mission, PathLike]) -> Mission:
    return m if isinstance(m, Mission) else Mission.load(os.fspath(m))


def fly(
    mission: Union[Mission, PathLike],
    controller: str = "dlqr",
    *,
    params: Optional[Params] = None,
    rate: float = 1000.0,
    rate_ref: Optional[float] = None,
    gain_source: str = "schedule",
    saturation: str = "rotor",
    reference: str = "timed",
    seed: Optional[int] = None,
    disturbance: Optional[Mapping[str, Any]] = None,
    noise: Optional[str] = None,
    sensors: Optional[str] = None,
    duration: Optional[float] = None,
    leg_time: Optional[float] = None,
    traj_time: Optional[float] = None,
    traj_min_time: bool = False,
    pseudo: bool = False,
    rate_plan: Optional[float] = None,
    init: Optional[Mapping[str, float]] = None,
    ground: bool = False,
    rtol: float = 1e-6,
    atol: float = 1e-9,
    measure: bool = False,
) -> Flight:
    """Fly one mission, as ``coreg fly MISSION`` with the flags of the same
    names does (same defaults, same checks, same messages, same numbers).

    Args:
        mission: a :class:`Mission` or a mission file (a bundled mission's
            name such as ``"square"`` works too).
        controller: ``"dlqr"`` (fixed rate) or ``"coreg"`` (co-regulation).
        params: the vehicle (default: the bundled Hummingbird set).
        rate: the DLQR's sampling rate, Hz, in [1, 1000].
        rate_ref: co-regulation's rate reference, Hz (default: the params').
        gain_source: ``"schedule"``, ``"dare"``, ``"fprb"`` (forward Riccati from
            the DARE solution), ``"fprb-q"`` or ``"fprb-zero"`` (from P_0 = Q or 0).
        saturation: ``"rotor"``, ``"px4"`` (yaw mixed last, as ``coreg serve``
            does), ``"channel"`` or ``"none"``.
        reference: ``"timed"`` waypoints or the LSPB ``"trajectory"``.
        seed: seed of every random stream (turbulence, sensor noise).
        disturbance: wind, turbulence, gusts and kicks (see
            :func:`coreg._options.disturbance_options`).
        noise: ``"gaussian"`` or ``"arma"`` motion-capture noise; implies
            ``sensors="mocap"`` unless ``sensors`` is given.
        sensors: ``"ideal"`` or ``"mocap"`` (default: the mission's, else ideal).
        measure: time the control task on the wall clock (only the CPU-time
            fields of ``json`` depend on it).
        The rest: as the ``coreg fly`` flags of the same names.

    Raises:
        CoregError: the options, mission or parameters were refused.
    """
    if noise is not None and sensors is None:
        sensors = "mocap"
    options = dict(
        controller=controller,
        rate=rate,
        rate_ref=rate_ref,
        gain_source=gain_source,
        saturation=saturation,
        reference=reference,
        seed=seed,
        noise=noise,
        sensors=sensors,
        duration=duration,
        leg_time=leg_time,
        traj_time=traj_time,
        traj_min_time=traj_min_time or None,
        pseudo=pseudo or None,
        rate_plan=rate_plan,
        init=init,
        ground=ground or None,
        rtol=rtol,
        atol=atol,
    )
    try:
        options.update(disturbance_options(disturbance))
    except ValueError as e:
        raise CoregError(str(e)) from None
    p = params if params is not None else Params.load()
    json_text, buffers = _native.fly(p, _mission(mission), _options_json(options), measure)
    return Flight(json_text, buffers)


def _options_json(options: Mapping[str, Any]) -> str:
    try:
        return to_json(options)
    except ValueError as e:
        raise CoregError(str(e)) from None
