"""The calibration protocol in simulation: M flights per airframe, landing points measured.

What an operator does with a real drone, and only what they could measure:

1. Place the drone at a start point (the task draws it: 1-2 m up, up to 1 m off the pad; the
   belief starts there, as after a take-off from a surveyed spot) and fly it along a random path
   that ends in a landing: :class:`CalibrationPilot` visits 0-2 random waypoints (|x|, |y| <=
   1 m, z in [0.5, 1.8] m, in the drone's believed frame) and then lands on a random spot within
   0.5 m of the pad, through the same DSLPID firmware as every agent.
2. Keep the drone's own log: times, believed velocity, believed attitude, believed path
   (the observations, 50 Hz).
3. Measure the true landing point "with a tape measure": the true position at touchdown.

Flights are flown in calm air (``land_calm_drift``, time limit 20 s) with the airframe under
calibration; a flight that does not land (a timeout or a crash) is discarded, counted, and the
next seed is flown. Calibration seeds start at :data:`CALIBRATION_SEED_BASE`, far from the
evaluation seeds (which start at 0): no calibration flight shares a start, wind or noise draw
with an evaluation landing. Every airframe flies the same routine (the same seeds).
"""

from __future__ import annotations

import math

import numpy as np

from baselines.error_model.basis import Basis, ErrorModelError, Flight
from baselines.error_model.fit import DEFAULT_RCOND, calibrate
from baselines.error_model.model_file import ErrorModel
from suite.batched.vector import VectorLanding
from suite.episode import seed_environment

CALIBRATION_SEED_BASE = 1_000_000_000
CALIBRATION_TASK = "land_calm_drift"
CALIBRATION_TIME_LIMIT_S = 20.0
DEFAULT_FLIGHTS = 30
DEFAULT_N = 500
DEFAULT_ALPHA = 0.05


class CalibrationPilot:
    """A random path ending in a landing (see the module docstring); seeded per flight."""

    name = "calibration-pilot"

    def __init__(self, seed: int, reach_m: float = 0.15):
        self.seed = int(seed)
        self.reach_m = reach_m
        self._plan: list[np.ndarray] = []

    def reset(self, observation=None) -> None:
        rng = np.random.default_rng([0xCA11, self.seed])
        count = int(rng.integers(0, 3))
        self._plan = [
            np.array([rng.uniform(-1, 1), rng.uniform(-1, 1), rng.uniform(0.5, 1.8)])
            for _ in range(count)
        ]
        rho, phi = 0.5 * math.sqrt(rng.uniform()), rng.uniform(-math.pi, math.pi)
        self._spot = np.array([rho * math.cos(phi), rho * math.sin(phi), 0.0])

    def act(self, observation) -> np.ndarray:
        p = np.asarray(observation["position"])
        while self._plan and np.linalg.norm(self._plan[0] - p) < self.reach_m:
            self._plan.pop(0)
        goal = self._plan[0] if self._plan else self._spot
        return 0.5 * (goal - p)


def _flight(flight_id: str, dt_s: float, obs: list, truth: list, outcome: str, seed: int) -> Flight:
    """A :class:`Flight` from an episode's observations and true positions (one per sample;
    the last true position is the measured landing point).
    """
    return Flight.from_euler(
        flight_id,
        dt_s * np.arange(len(obs)),
        np.array([o["velocity"] for o in obs]),
        np.array([o["euler"] for o in obs]),
        np.array([o["position"] for o in obs]),
        true_end_m=np.array(truth[-1], dtype=float),
        true_position_m=np.array(truth),
        meta={"seed": int(seed), "outcome": outcome},
    )


def record_flight(env, agent, seed: int, flight_id: str) -> tuple[Flight, dict]:
    """Fly one episode and return the drone's log as a :class:`Flight` (true landing point
    included; the true path too, for analysis only) and the episode record.
    """
    seed_environment(env, seed)
    ts = env.reset()
    agent.reset(ts.observation)
    dt = env.control_timestep()
    obs = [ts.observation]
    truth = [env.physics.position().copy()]
    while not ts.last():
        ts = env.step(agent.act(ts.observation))
        obs.append(ts.observation)
        truth.append(env.physics.position().copy())
    m = env.task.metrics
    rec = m.as_dict()
    rec["seed"] = int(seed)
    return _flight(flight_id, dt, obs, truth, m.outcome, seed), rec


#: worlds the calibration flights are flown on together (suite.batched.vector; the flights are the
#: same as one at a time, bit for bit: tests/test_error_model.py)
CALIBRATION_WORLDS = 32


def calibration_flights(
    airframe,
    flights: int = DEFAULT_FLIGHTS,
    seed_base: int = CALIBRATION_SEED_BASE,
    progress=None,
    max_attempts: int | None = None,
) -> tuple[list[Flight], int]:
    """Fly ``flights`` landed calibration flights with ``airframe`` (an id or an
    :class:`suite.drift.Airframe`); returns them and how many attempts were discarded.

    Seeds are flown in order, as many at a time as are still missing (on batched worlds), and
    the first ``flights`` that land are kept: the same flights as flying one seed after the
    other and stopping at the ``flights``-th landing.
    """
    if isinstance(flights, bool) or not isinstance(flights, (int, np.integer)) or flights < 1:
        raise ErrorModelError(f"the number of calibration flights must be >= 1, got {flights!r}")
    kwargs = {"airframe": airframe, "time_limit_s": CALIBRATION_TIME_LIMIT_S}
    vec = VectorLanding(
        CALIBRATION_TASK,
        nworlds=min(int(flights), CALIBRATION_WORLDS),
        nthread=1,
        task_kwargs=kwargs,
    )
    dt = vec.cfg.control_dt_s
    name = airframe if isinstance(airframe, (int, np.integer)) else "custom"
    out: list[Flight] = []
    discarded = 0
    limit = max_attempts if max_attempts is not None else 3 * int(flights) + 10
    k = 0
    while len(out) < flights:
        if k >= limit:
            raise ErrorModelError(
                f"only {len(out)} of {k} calibration flights of airframe "
                f"{name} landed; cannot calibrate"
            )
        seeds = [seed_base + k + j for j in range(min(flights - len(out), limit - k))]
        traces: list = []
        recs = vec.run(None, seeds, agent_for_seed=CalibrationPilot, traces=traces)
        for seed, rec, (obs, truth) in zip(seeds, recs, traces, strict=True):
            k += 1
            if rec["outcome"] != "landed":
                discarded += 1
                continue
            out.append(_flight(f"airframe{name}-cal{seed}", dt, obs, truth, rec["outcome"], seed))
            if progress is not None:
                progress(rec)
    return out, discarded


def airframe_id(airframe) -> int | None:
    return int(airframe) if isinstance(airframe, (int, np.integer)) else None


def calibrate_airframe(
    airframe,
    flights: int = DEFAULT_FLIGHTS,
    basis: Basis | None = None,
    rcond: float = DEFAULT_RCOND,
    progress=None,
    pool: list[Flight] | None = None,
    discarded: int | None = None,
) -> ErrorModel:
    """Fly the protocol for one airframe and fit ``basis`` (default: Eq. 2, N = 500).

    ``pool``: already flown calibration flights of this airframe to use (the first
    ``flights`` of them) instead of flying new ones (``discarded``: how many of its attempts
    did not land, for the record).
    """
    basis = basis or Basis("spherical", DEFAULT_N, DEFAULT_ALPHA)
    if pool is None:
        pool, discarded = calibration_flights(airframe, flights, progress=progress)
    if len(pool) < flights:
        raise ErrorModelError(f"the pool has {len(pool)} calibration flights, {flights} asked")
    used = pool[:flights]
    fit = calibrate(used, basis, rcond=rcond)
    prov = {
        "task": CALIBRATION_TASK,
        "time_limit_s": CALIBRATION_TIME_LIMIT_S,
        "pilot": CalibrationPilot.name,
        "seeds": [f.meta.get("seed") for f in used],
        "discarded_flights": discarded,
        "measured": "true landing point (tape measure)",
        "metadata": "believed velocity and attitude, 50 Hz",
    }
    return ErrorModel.from_fit(fit, airframe_id(airframe), prov)
