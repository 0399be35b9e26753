"""Validation through the simulator: held-out flights replayed with the given and the
identified parameter set.

:func:`validate` splits the flights (by flight, seeded), runs the loop
(:func:`suite.sysid.identify`) on the training flights, builds the identified parameter set
(:func:`suite.sysid.paramset.build`, what ``--params-out`` writes) and replays every held-out
flight through MuJoCo (:mod:`suite.sysid.simreplay`) with the set as given and with the
identified set, from the same start points over the same horizon as the regression's rollout
error. Beside them: the regression's own rollout error on the same held-out flights, with the
declared model refitted to the training flights and with the identified model.
"""

from __future__ import annotations

import tomllib
from dataclasses import dataclass
from typing import Any

import numpy as np

from suite import params as params_lib
from suite.flightlog import FlightLog
from suite.sysid import data as data_lib
from suite.sysid import paramset, simreplay
from suite.sysid import rollout as rollout_lib
from suite.sysid.data import SysidError
from suite.sysid.trace import SysidConfig, SysidResult, identify, plain

#: how many held-out flights get a plot of simulated against measured positions
PLOT_FLIGHTS = 3
#: the fewest flights a validation takes: 2 to identify on, 1 held out
MIN_FLIGHTS = 3


@dataclass
class Validation:
    """A validated run: the loop on the training flights, the identified set, the document
    (``result.report["validation"]``), and the replays kept for the plots.
    """

    result: SysidResult
    identified: params_lib.ParameterSet
    identified_toml: str
    replays: dict[str, dict[str, simreplay.Replay]]  # flight -> {"given", "identified"}
    logs: dict[str, FlightLog]
    flights: dict[str, data_lib.FlightData]


def split_flights(n: int, fraction: float, seed: int) -> tuple[list[int], list[int]]:
    """(training, held-out) flight indices: a seeded permutation, ``fraction`` of the flights
    (at least 1) held out, at least 2 left for training.
    """
    if n < MIN_FLIGHTS:
        raise SysidError(
            f"--validate needs at least 3 flights (2 to identify on, 1 held out), got {n}"
        )
    k = int(np.clip(round(fraction * n), 1, n - 2))
    order = np.random.default_rng(seed).permutation(n)
    return sorted(int(i) for i in order[k:]), sorted(int(i) for i in order[:k])


def identified_set(result: SysidResult, name: str) -> tuple[str, params_lib.ParameterSet]:
    """(TOML text, parameter set) of the identified set, built as ``--params-out`` writes it."""
    text, _ = paramset.build(result, name)
    return text, params_lib.from_dict(tomllib.loads(text), source=f"<identified {name}>")


def validate(
    logs: list[FlightLog],
    params: str,
    config: SysidConfig | None = None,
    thrust_stand=None,
    holdout_fraction: float = 0.2,
    name: str | None = None,
    progress=None,
) -> Validation:
    """Identifies on the training flights and replays the held-out ones through the simulator
    with the given and the identified set (see the module docstring).
    """
    config = config or SysidConfig()
    say = progress or (lambda msg: None)
    train, held = split_flights(len(logs), holdout_fraction, config.seed)
    say(f"validation: {len(train)} flights to identify on, {len(held)} held out")
    result = identify([logs[i] for i in train], params, config, thrust_stand, progress)
    given = params_lib.load(params)
    set_name = name or f"{given.name}-fitted"
    text, ident = identified_set(result, set_name)

    m = result.model
    rest = float(_rest(m.params))
    cfg = config
    per_flight: dict[str, dict[str, Any]] = {}
    replays, kept_logs, kept_fd = {}, {}, {}
    sim_cache: dict[tuple[str, float], simreplay.Simulator] = {}
    for i in held:
        log = logs[i]
        fd = data_lib.prepare(log, m.design.veh, m.motor_map, rest, cfg.window_s, cfg.min_height_m)
        starts, _ = rollout_lib.start_points(fd, cfg.horizon_s, cfg.rollout_stride_s)
        keep = len(replays) < PLOT_FLIGHTS and starts.size > 0
        dt = float(np.median(np.diff(fd.t)))
        rep = {}
        for key, p in (("given", given), ("identified", ident)):
            sim = sim_cache.get((key, dt)) or simreplay.Simulator(p, dt)
            sim_cache[(key, dt)] = sim
            rep[key] = simreplay.replay_flight(
                p, log, fd, cfg.horizon_s, cfg.rollout_stride_s, starts, keep, sim
            )
        reg = {}
        for key, spec, theta in (
            ("declared_refit", m.declared_spec, m.declared_theta),
            ("identified", m.spec, m.theta),
        ):
            reg[key] = rollout_lib.rollout_many(
                [fd], spec, theta, m.design.veh, cfg.horizon_s, cfg.rollout_stride_s
            )[0]
        per_flight[fd.flight_id] = {
            "starts": int(starts.size),
            "simulator_given": simreplay.rms([rep["given"].errors_m]),
            "simulator_identified": simreplay.rms([rep["identified"].errors_m]),
            "regression_declared_refit": simreplay.rms([reg["declared_refit"]]),
            "regression_identified": simreplay.rms([reg["identified"]]),
            "commands_above_limit_given": rep["given"].clipped_fraction,
            "commands_above_limit_identified": rep["identified"].clipped_fraction,
        }
        per_flight[fd.flight_id]["_errors"] = {
            "simulator_given": rep["given"].errors_m,
            "simulator_identified": rep["identified"].errors_m,
            "regression_declared_refit": reg["declared_refit"],
            "regression_identified": reg["identified"],
        }
        if keep:
            replays[fd.flight_id] = rep
            kept_logs[fd.flight_id] = log
            kept_fd[fd.flight_id] = fd
    overall = {
        key: simreplay.rms([f["_errors"][key] for f in per_flight.values()])
        for key in (
            "simulator_given",
            "simulator_identified",
            "regression_declared_refit",
            "regression_identified",
        )
    }
    for f in per_flight.values():
        f.pop("_errors")
    if not all(np.isfinite(v) for v in overall.values()):
        raise SysidError(
            f"no held-out flight has {cfg.horizon_s} s of consecutive good airborne samples "
            "to replay"
        )
    ratio = overall["simulator_identified"] / overall["simulator_given"]
    doc = {
        "heldout_flights": [logs[i].flight_id for i in held],
        "training_flights": len(train),
        "split": f"by flight, seeded permutation (seed {cfg.seed}), "
        f"{len(held)} of {len(logs)} held out",
        "metric": {
            "name": "simulator_replay_position_error_rms",
            "unit": "m",
            "description": (
                f"RMS over start points (every {cfg.rollout_stride_s} s of the held-out "
                f"flights) of the distance between logged and simulated centre of mass after "
                f"{cfg.horizon_s} s: the MuJoCo simulator of the parameter set, set to the "
                "logged state and driven open loop by the logged inputs through the set's "
                "motor map"
            ),
        },
        "given_set": given.name,
        "identified_set": set_name,
        "simulator_given": overall["simulator_given"],
        "simulator_identified": overall["simulator_identified"],
        "simulator_ratio": ratio,
        "regression_declared_refit": overall["regression_declared_refit"],
        "regression_identified": overall["regression_identified"],
        "regression_note": (
            "the regression's own open-loop rollout error (suite.sysid.rollout) on the same "
            "held-out flights and start points: the declared model refitted to the training "
            "flights, and the identified model"
        ),
        "per_flight": per_flight,
        "hover_margin_identified": _hover_margin(ident),
        "hover_margin_given": _hover_margin(given),
    }
    rep_doc = result.report
    rep_doc["validation"] = plain(doc)
    rep_doc["heldout_error_before"] = doc["simulator_given"]
    rep_doc["heldout_error_after"] = doc["simulator_identified"]
    rep_doc["heldout_error_ratio"] = ratio
    rep_doc["heldout_error_kind"] = (
        "simulator replay of the held-out flights: before = the set as given, after = the "
        "identified set"
    )
    rep_doc["heldout_error_per_flight"] = {
        "before": {k: v["simulator_given"] for k, v in per_flight.items()},
        "after": {k: v["simulator_identified"] for k, v in per_flight.items()},
    }
    return Validation(result, ident, text, replays, kept_logs, kept_fd)


def _rest(p: params_lib.ParameterSet) -> float:
    from suite.crazyflie import make_physics

    return float(make_physics(p).rest_height())


def _hover_margin(p: params_lib.ParameterSet) -> float:
    """Maximum total thrust over weight: 4 kf omega_max^2 (with the rotor scales) / m g."""
    om = p.max_rotor_speed_rad_s
    return float(sum(k * om**2 for k in p.kf_n_s2_per_rad2) / p.weight_n)
