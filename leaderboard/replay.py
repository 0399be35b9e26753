"""Visual replays of one episode as a rerun recording (.rrd, rerun-sdk 0.41).

:func:`record_episode` runs the episode through :func:`suite.episode.run_episode` (so the
replay is exactly the evaluated episode, same record) with a :class:`Recorder` as its observer,
and writes a .rrd that opens laid out (the blueprint is saved in the file).

Entities (world frame, z up, metres; timelines ``step`` (control steps) and ``time`` (s)):

=================================  ===========================================================
``world/drone``                    the true pose of the body frame (Transform3D; rerun's
                                   quaternions are x, y, z, w, MuJoCo's w, x, y, z)
``world/drone/hull|arms|rotors``   the body shape at true scale (static, in the body frame)
``world/trajectory/true``          the true path of the centre of mass so far
``world/trajectory/believed``      the drone's belief (what the agent observes) so far
``world/trajectory/corrected``     the corrected belief of a correcting agent (``+corr``):
                                   the belief plus the agent's live error estimate
``world/pad``, ``world/target``    the landing pad, the target T and the reward's radius c
``world/wind``                     the wind (m/s) on a grid of arrows, every ``wind_every``
                                   control steps (arrow length = wind x ``wind_scale_s``)
``world/wind_at_drone``            the wind at the drone (same scale)
``world/landing``                  the landing point and its radial error (at the end)
``plots/height``                   true and believed height of the centre of mass (m)
``plots/radial_error``             true and believed xy distance to the target (m)
``plots/wind_speed``               wind speed at the drone (m/s)
``plots/rotor_speeds``             the four rotor speeds (rad/s)
``plots/reward``                   the step reward (Eq. 8)
``episode``                        a text document: agent, task, seed, airframe, outcome
=================================  ===========================================================

The recording is streamed into memory and written by :func:`leaderboard.results.write_bytes`
(temporary file, then rename), so a failed write (a full disk) raises OSError naming the file
and leaves no temporary file. Only the recorded timelines are kept (``log_time`` and
``log_tick`` are off). The bytes of two recordings of one episode differ (rerun gives every
chunk and row a fresh time-based id and the recording its start time); what they hold is the
same: :func:`content` reads it back without those ids.

rerun is imported inside the functions (an optional extra, ``viz``).
"""

from __future__ import annotations

import math
import os
from typing import Any

import numpy as np

from leaderboard.results import write_bytes
from suite.episode import run_episode
from suite.landing import TARGET_M

TRUE_COLOR = (30, 110, 230)
BELIEVED_COLOR = (230, 120, 20)
CORRECTED_COLOR = (30, 170, 80)


def wind_grid(
    half_width_m: float = 1.5, top_m: float = 2.0, n_xy: int = 7, heights_m=(0.25, 0.75, 1.25, 1.75)
) -> np.ndarray:
    """(n, 3) world points where the wind is drawn: an n_xy x n_xy grid at a few heights."""
    xs = np.linspace(-half_width_m, half_width_m, n_xy)
    pts = [(x, y, z) for z in heights_m if z <= top_m for y in xs for x in xs]
    return np.array(pts, dtype=float)


def _speed_colors(v: np.ndarray, vmax: float) -> np.ndarray:
    """Blue (still) to red (vmax and above), (n, 3) uint8."""
    f = np.clip(np.linalg.norm(v, axis=1) / max(vmax, 1e-9), 0.0, 1.0)[:, None]
    lo, hi = np.array([60, 120, 220]), np.array([220, 40, 40])
    return (lo + (hi - lo) * f).astype(np.uint8)


def corrected_position(agent, believed_m: np.ndarray) -> np.ndarray | None:
    """The corrected belief of a correcting agent, else None.

    A ``+corr`` agent (:class:`baselines.correction.CorrectedAgent`) hands its wrapped agent the
    belief plus its live estimate of (true - believed), ``agent.live.error_m`` (world frame, m).
    """
    err = getattr(getattr(agent, "live", None), "error_m", None)
    return None if err is None else believed_m + np.asarray(err, dtype=float)


def blueprint():
    import rerun.blueprint as rrb

    plots = [
        rrb.TimeSeriesView(origin=f"/plots/{name}", name=title)
        for name, title in (
            ("height", "height (m)"),
            ("radial_error", "radial error (m)"),
            ("wind_speed", "wind at the drone (m/s)"),
            ("rotor_speeds", "rotor speeds (rad/s)"),
            ("reward", "reward (Eq. 8)"),
        )
    ]
    return rrb.Blueprint(
        rrb.Horizontal(
            rrb.Vertical(
                rrb.Spatial3DView(origin="/world", name="world (z up, m)"),
                rrb.TextDocumentView(origin="/episode", name="episode"),
                row_shares=[5, 1],
            ),
            rrb.Vertical(*plots),
            column_shares=[3, 2],
        ),
        collapse_panels=True,
    )


class Recorder:
    """An observer for :func:`suite.episode.run_episode` that logs every step to ``rec``."""

    def __init__(
        self, rec, agent, wind_every: int = 5, wind_scale_s: float = 0.15, strip_every: int = 2
    ):
        self.rec = rec
        self.agent = agent
        self.wind_every = int(wind_every)
        self.wind_scale_s = float(wind_scale_s)
        self.strip_every = int(strip_every)
        self.grid = wind_grid()
        self.true: list[np.ndarray] = []
        self.believed: list[np.ndarray] = []
        self.corrected: list[np.ndarray] = []
        self.step = 0
        self.vmax = 1.0

    # ---- the static scene, once per episode ----
    def _scene(self, env) -> None:
        import rerun as rr

        rec, physics = self.rec, env.physics
        rec.log("world", rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
        p = physics.params
        named = physics.named.model
        hull = np.asarray(named.geom_size["cf2_hull"], dtype=float)
        rec.log(
            "world/drone/hull",
            rr.Boxes3D(half_sizes=[hull], colors=[(40, 40, 40)], fill_mode="solid"),
            static=True,
        )
        rotors = np.asarray(p.rotor_positions_m, dtype=float)
        rec.log(
            "world/drone/arms",
            rr.LineStrips3D([[np.zeros(3), r] for r in rotors], radii=0.002, colors=[(60, 60, 60)]),
            static=True,
        )
        rec.log(
            "world/drone/rotors",
            rr.Cylinders3D(
                lengths=[0.002] * len(rotors),
                radii=[p.prop_radius_m] * len(rotors),
                centers=rotors + np.array([0.0, 0.0, 0.005]),
                colors=[(200, 60, 60), (60, 60, 200), (200, 60, 60), (60, 60, 200)][: len(rotors)],
            ),
            static=True,
        )
        rec.log(
            "world/pad",
            rr.Cylinders3D(
                lengths=[0.004], radii=[0.1], centers=[(0, 0, -0.002)], colors=[(120, 200, 120)]
            ),
            static=True,
        )
        ring = [
            (0.2 * math.cos(a), 0.2 * math.sin(a), 0.001) for a in np.linspace(0, 2 * math.pi, 65)
        ]
        rec.log(
            "world/pad/precision_radius",
            rr.LineStrips3D([ring], colors=[(90, 150, 90)]),
            static=True,
        )

        rec.log(
            "world/target",
            rr.Points3D([TARGET_M], radii=0.01, colors=[(0, 0, 0)], labels=["target T"]),
            static=True,
        )
        rec.log(
            "plots/height",
            rr.SeriesLines(names=["true", "believed"], colors=[TRUE_COLOR, BELIEVED_COLOR]),
            static=True,
        )
        rec.log(
            "plots/radial_error",
            rr.SeriesLines(names=["true", "believed"], colors=[TRUE_COLOR, BELIEVED_COLOR]),
            static=True,
        )
        rec.log(
            "plots/rotor_speeds",
            rr.SeriesLines(names=[f"rotor {i}" for i in range(4)]),
            static=True,
        )
        # the colour scale: the 95th percentile of the grid's wind speeds at the start
        speeds = np.linalg.norm(physics.wind_velocity(self.grid), axis=1)
        self.vmax = max(1e-3, float(np.quantile(speeds, 0.95)))

    # ---- every step ----
    def __call__(self, env, ts, action) -> None:
        import rerun as rr

        rec, physics = self.rec, env.physics
        if action is None:
            self._scene(env)
            self.step = 0
        else:
            self.step += 1
        rec.set_time("step", sequence=self.step)
        rec.set_time("time", duration=physics.time())
        q = np.asarray(physics.data.qpos[3:7], dtype=float)  # w, x, y, z
        rec.log(
            "world/drone",
            rr.Transform3D(
                translation=np.asarray(physics.data.qpos[0:3], dtype=float),
                quaternion=rr.Quaternion(xyzw=[q[1], q[2], q[3], q[0]]),
            ),
        )
        true_p = physics.position()
        bel_p = np.asarray(ts.observation["position"], dtype=float).copy()
        target = np.asarray(ts.observation["target"], dtype=float)
        self.true.append(true_p)
        self.believed.append(bel_p)
        corr = corrected_position(self.agent, bel_p)
        if corr is not None:
            self.corrected.append(corr)
        if self.step % self.strip_every == 0 or ts.last():
            rec.log(
                "world/trajectory/true",
                rr.LineStrips3D([self.true], colors=[TRUE_COLOR], radii=0.003),
            )
            rec.log(
                "world/trajectory/believed",
                rr.LineStrips3D([self.believed], colors=[BELIEVED_COLOR], radii=0.002),
            )
            if len(self.corrected) > 1:
                rec.log(
                    "world/trajectory/corrected",
                    rr.LineStrips3D([self.corrected], colors=[CORRECTED_COLOR], radii=0.002),
                )
        w_drone = physics.wind_velocity()
        rec.log(
            "world/wind_at_drone",
            rr.Arrows3D(
                vectors=[w_drone * self.wind_scale_s], origins=[true_p], colors=[(200, 0, 200)]
            ),
        )
        if self.step % self.wind_every == 0 or ts.last():
            w = physics.wind_velocity(self.grid)
            rec.log(
                "world/wind",
                rr.Arrows3D(
                    vectors=w * self.wind_scale_s,
                    origins=self.grid,
                    colors=_speed_colors(w, self.vmax),
                    radii=0.003,
                ),
            )
        h_rest = physics.rest_height()
        rec.log("plots/height", rr.Scalars([true_p[2] - h_rest, bel_p[2] - h_rest]))
        rec.log(
            "plots/radial_error",
            rr.Scalars(
                [
                    math.hypot(true_p[0] - target[0], true_p[1] - target[1]),
                    math.hypot(bel_p[0] - target[0], bel_p[1] - target[1]),
                ]
            ),
        )
        rec.log("plots/wind_speed", rr.Scalars(float(np.linalg.norm(w_drone))))
        rec.log("plots/rotor_speeds", rr.Scalars(physics.rotor_speeds()))
        if ts.reward is not None:
            rec.log("plots/reward", rr.Scalars(float(ts.reward)))

    def finish(self, record: dict[str, Any], title: str) -> None:
        """Log the landing point with its error, and the episode's text."""
        import rerun as rr

        rec = self.rec
        fp = record["final_position_m"]
        err = record["radial_error_m"]
        if fp[0] is not None and fp[1] is not None:
            pt = [fp[0], fp[1], 0.0]
            label = (
                f"{record['outcome']}: radial error "
                f"{'-' if err is None else f'{1000 * err:.1f} mm'}"
            )
            rec.log(
                "world/landing",
                rr.Points3D([pt], radii=0.012, colors=[(220, 30, 30)], labels=[label]),
            )
            rec.log(
                "world/landing/error",
                rr.LineStrips3D([[[0.0, 0.0, 0.001], pt]], colors=[(220, 30, 30)], radii=0.003),
            )
        lines = [
            f"# {title}",
            "",
            f"- outcome: **{record['outcome']}** {record.get('reason') or ''}",
            f"- radial error: {'-' if err is None else f'{1000 * err:.1f} mm'}",
            f"- landing time: {record['landing_time_s']} s",
            f"- touchdown speed: {record['touchdown_speed_m_s']} m/s",
            f"- max tilt: {record['max_tilt_rad']} rad, energy {record['energy_j']} J",
            f"- return: {record['episode_return']}, steps: {record['steps']}",
        ]
        rec.log(
            "episode", rr.TextDocument("\n".join(lines), media_type="text/markdown"), static=True
        )


def record_episode(
    env,
    agent,
    seed: int,
    path: str | os.PathLike,
    title: str,
    recording_id: str | None = None,
    wind_every: int = 5,
) -> dict[str, Any]:
    """Run one episode with ``agent`` in ``env`` and write its replay to ``path`` (.rrd).

    The recording is kept in memory and written when complete (a temporary file beside
    ``path``, then renamed); a failed write raises OSError and leaves no temporary file.
    Returns the episode's record (as :func:`suite.episode.run_episode`).
    """
    import rerun as rr

    rec = rr.RecordingStream("crazyland", recording_id=recording_id or title)
    try:
        rec.set_log_time_enabled(False)
        rec.set_log_tick_enabled(False)
        stream = rec.binary_stream()
        rec.send_blueprint(blueprint(), make_active=True, make_default=True)
        recorder = Recorder(rec, agent, wind_every=wind_every)
        record = run_episode(env, agent, seed, observer=recorder)
        recorder.finish(record, title)
        rec.flush()
        data = stream.read(flush=True) or b""
    finally:
        rec.disconnect()
    write_bytes(path, data)
    return record


def content(path: str | os.PathLike) -> dict[str, list]:
    """What a replay holds, per entity: its rows (recorded timelines and components) in
    timeline order, without rerun's chunk and row ids or the recording's start time; two
    recordings of one episode give the same content.
    """
    from rerun.chunk import RrdReader

    out: dict[str, list] = {}
    for chunk in RrdReader(str(path)).stream():
        batch = chunk.to_record_batch()
        names = [
            n for n in batch.schema.names if n != "rerun.controls.RowId" and "start_time" not in n
        ]
        if not names:
            continue
        cols = [batch.column(n).to_pylist() for n in names]
        rows = out.setdefault(chunk.entity_path, [])
        rows.extend(tuple(zip(names, r, strict=True)) for r in zip(*cols, strict=True))
    return {e: sorted(rows, key=repr) for e, rows in sorted(out.items())}
