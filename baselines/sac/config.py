"""The SAC training config: reading, merging and checking it, and the run folder's identity.

:func:`load_config` reads ``config.toml`` next to this file and merges a user file over it
(unknown keys and wrong types are errors that name the key and the file); :func:`check_config`
refuses impossible values, naming the file and the key. :func:`check_run_folder` refuses an
output folder that holds another run or files that are not a run's. The module imports neither
torch nor torchrl, so ``crazyland train`` checks its input before it loads them.
"""

from __future__ import annotations

import copy
import json
import math
import os
import tomllib
from dataclasses import dataclass
from pathlib import Path

from baselines.features import ActionMap
from suite.episode import SEED_MAX

CONFIG_PATH = Path(__file__).with_name("config.toml")
#: the hidden layers' activations (``network.activation``)
ACTIVATION_NAMES = ("relu", "tanh", "elu")
#: the most training environments (``collector.envs``): one environment or process each
MAX_ENVS = 1024


class ConfigError(ValueError):
    """A config file with an unknown key, a wrong type or an impossible value."""


# ---- configuration ----
def _merge(base: dict, over: dict, where: str, path: str) -> dict:
    out = copy.deepcopy(base)
    for k, v in over.items():
        key = f"{where}.{k}" if where else k
        if k not in base:
            raise ConfigError(f"{path}: unknown key {key!r}; valid: {', '.join(sorted(base))}")
        if isinstance(base[k], dict):
            if not isinstance(v, dict):
                raise ConfigError(f"{path}: {key} must be a table")
            out[k] = _merge(base[k], v, key, path)
            continue
        ok = type(v) is type(base[k]) or (isinstance(base[k], float) and type(v) is int)
        if not ok:
            raise ConfigError(
                f"{path}: {key} must be {type(base[k]).__name__}, got {type(v).__name__} {v!r}"
            )
        out[k] = float(v) if isinstance(base[k], float) else v
    return out


def _fill(cfg: dict, defaults: dict) -> dict:
    """``cfg`` with every key it lacks taken from ``defaults``, recursively (its own kept)."""
    out = copy.deepcopy(cfg)
    for k, v in defaults.items():
        if k not in out:
            out[k] = copy.deepcopy(v)
        elif isinstance(v, dict) and isinstance(out[k], dict):
            out[k] = _fill(out[k], v)
    return out


def with_defaults(cfg: dict) -> dict:
    """A recorded config as the code reads it today: every key it lacks takes its default, but
    ``network.actor_hidden`` the recorded ``network.hidden`` (what an absent one meant, as
    :func:`actor_hidden` reads it). A run recorded before a key existed thus reads as the values
    that reproduce it; its own keys, known or not, are kept.
    """
    out = _fill(cfg, load_config())
    net = cfg.get("network")
    if isinstance(net, dict) and "actor_hidden" not in net and "hidden" in net:
        out["network"]["actor_hidden"] = actor_hidden(cfg)
    return out


def config_differences(a: dict, b: dict, where: str = "") -> list[str]:
    """The dotted keys whose values differ between two configs (present in only one included)."""
    out = []
    for k in sorted(set(a) | set(b)):
        key = f"{where}.{k}" if where else k
        x, y = a.get(k), b.get(k)
        if isinstance(x, dict) and isinstance(y, dict):
            out += config_differences(x, y, key)
        elif x != y or (k in a) != (k in b):
            out.append(key)
    return out


def load_config(path: str | os.PathLike | None = None, overrides: dict | None = None) -> dict:
    """The default config, with a user TOML file and then ``overrides`` merged over it."""
    with open(CONFIG_PATH, "rb") as f:
        cfg = tomllib.load(f)
    if path is not None:
        try:
            with open(path, "rb") as f:
                user = tomllib.load(f)
        except tomllib.TOMLDecodeError as e:
            raise ConfigError(f"{path}: not valid TOML ({e})") from None
        except OSError as e:
            raise ConfigError(f"{path}: cannot read the config ({e.strerror or e})") from None
        cfg = _merge(cfg, user, "", str(path))
    if overrides:
        cfg = _merge(cfg, overrides, "", "overrides")
    check_config(cfg, str(path or CONFIG_PATH))
    return cfg


def _need(cond: bool, path: str, key: str, msg: str) -> None:
    """Raises :class:`ConfigError` ``PATH: KEY MSG`` unless ``cond``."""
    if not cond:
        raise ConfigError(f"{path}: {key} {msg}")


def _is_int(v) -> bool:
    return isinstance(v, int) and not isinstance(v, bool)


def _count(cfg: dict, path: str, key: str, lo: int, why: str = "") -> None:
    """Raises :class:`ConfigError` unless the dotted ``key`` is a whole number >= ``lo``."""
    table, name = key.split(".")
    v = cfg[table][name]
    _need(_is_int(v) and v >= lo, path, key, f"must be a whole number >= {lo}{why}, got {v!r}")


def _check_finite(value, path: str, key: str) -> None:
    """Raises :class:`ConfigError` naming the first number under ``value`` that is inf or nan."""
    if isinstance(value, dict):
        for k, v in value.items():
            _check_finite(v, path, f"{key}.{k}" if key else k)
    elif isinstance(value, list):
        for v in value:
            _check_finite(v, path, key)
    elif isinstance(value, float):
        _need(math.isfinite(value), path, key, f"must be a finite number, got {value!r}")


def _check_eval(cfg: dict, path: str, tasks: list[str]) -> None:
    """Checks the ``eval`` table: known tasks, episode count, seeds and period."""
    ev = cfg["eval"]
    _need(len(ev["tasks"]) > 0, path, "eval.tasks", "must name at least one task")
    for t in ev["tasks"]:
        _need(t in tasks, path, "eval.tasks", f"has unknown task {t!r}")
    _count(cfg, path, "eval.episodes", 1)
    _count(cfg, path, "eval.every_episodes", 1)
    _count(cfg, path, "eval.seed", 0)
    last = ev["seed"] + ev["episodes"] - 1
    _need(
        last <= SEED_MAX,
        path,
        "eval.seed",
        f"+ eval.episodes - 1 must be at most {SEED_MAX} (2^32 - 1, the largest seed), got {last}",
    )


def _check_tasks_and_network(cfg: dict, path: str) -> None:
    """Checks the ``env``, ``eval`` and ``network`` tables."""
    import suite

    tasks = [t for _, t in suite.ALL_TASKS]
    _need(cfg["env"]["task"] in tasks, path, "env.task", f"must be one of {', '.join(tasks)}")
    _check_eval(cfg, path, tasks)
    rng = cfg["env"]["w_max_range_per_s"]
    _need(
        len(rng) == 0
        or (len(rng) == 2 and all(type(x) in (int, float) for x in rng) and 0 <= rng[0] <= rng[1]),
        path,
        "env.w_max_range_per_s",
        f"must be [] or [lo, hi] with 0 <= lo <= hi (1/s), got {rng!r}",
    )
    dr = cfg["env"]["drift_scale_range"]
    _need(
        len(dr) == 2
        and all(type(x) in (int, float) and math.isfinite(x) for x in dr)
        and 0 <= dr[0] <= dr[1],
        path,
        "env.drift_scale_range",
        "must be [lo, hi] with 0 <= lo <= hi",
    )
    rs = cfg["env"]["reward_scale"]
    _need(rs > 0, path, "env.reward_scale", f"must be positive, got {rs!r}")
    net = cfg["network"]
    _need(
        all(isinstance(h, int) and h > 0 for h in net["hidden"]),
        path,
        "network.hidden",
        "must be positive integers",
    )
    _need(
        all(isinstance(h, int) and h > 0 for h in net["actor_hidden"]),
        path,
        "network.actor_hidden",
        "must be positive integers ([]: a linear actor)",
    )
    _need(
        net["init_scale"] > 0,
        path,
        "network.init_scale",
        f"must be positive, got {net['init_scale']!r}",
    )
    f = cfg["features"]
    tau_s, scale = f["disturbance_tau_s"], f["disturbance_scale_m_s2"]
    _need(tau_s >= 0, path, "features.disturbance_tau_s", f"must be >= 0, got {tau_s!r}")
    _need(scale > 0, path, "features.disturbance_scale_m_s2", f"must be > 0, got {scale!r}")
    _need(
        isinstance(cfg["critic"]["privileged"], bool),
        path,
        "critic.privileged",
        "must be true or false",
    )
    _need(
        net["activation"] in ACTIVATION_NAMES,
        path,
        "network.activation",
        f"must be one of {', '.join(ACTIVATION_NAMES)}",
    )


def _check_collector_and_optim(cfg: dict, path: str) -> None:
    """Checks the ``collector``, ``optim``, ``replay`` and ``checkpoint`` tables."""
    col, o = cfg["collector"], cfg["optim"]
    for key in ("frames_per_batch", "envs", "threads"):
        ok = isinstance(col[key], int) and not isinstance(col[key], bool) and col[key] > 0
        _need(ok, path, f"collector.{key}", f"must be a positive integer, got {col[key]!r}")
    _need(
        col["envs"] <= MAX_ENVS,
        path,
        "collector.envs",
        f"must be at most {MAX_ENVS} (one environment or process each), got {col['envs']}",
    )
    kinds = ("batched", "parallel")
    _need(col["env_kind"] in kinds, path, "collector.env_kind", "must be 'batched' or 'parallel'")
    _need(
        col["frames_per_batch"] % col["envs"] == 0,
        path,
        "collector.frames_per_batch",
        "must be a multiple of collector.envs",
    )
    for key in ("episodes", "frames", "init_random_frames"):
        _count(cfg, path, f"collector.{key}", 0)
    _count(cfg, path, "optim.batch_size", 1)
    _count(cfg, path, "optim.actor_start_frames", 0)
    for key in ("lr", "utd_ratio", "alpha_init"):
        _need(o[key] > 0, path, f"optim.{key}", f"must be positive, got {o[key]!r}")
    te = o["target_entropy"]
    _need(
        te == "auto" or _is_float_text(te),
        path,
        "optim.target_entropy",
        f'must be "auto" or a finite number (as text), got {te!r}',
    )
    _need(0 < o["gamma"] <= 1, path, "optim.gamma", "must be in (0, 1]")
    _need(
        isinstance(o["n_steps"], int) and o["n_steps"] >= 1,
        path,
        "optim.n_steps",
        "must be an integer >= 1",
    )
    _need(0 <= o["policy_ema"] < 1, path, "optim.policy_ema", "must be in [0, 1)")
    _need(
        o["actor_lr"] >= 0,
        path,
        "optim.actor_lr",
        f"must be >= 0 (0: optim.lr), got {o['actor_lr']!r}",
    )
    losses = ("l2", "smooth_l1", "l1")
    _need(o["loss_function"] in losses, path, "optim.loss_function", "must be l2, smooth_l1 or l1")
    _need(0 < o["tau"] <= 1, path, "optim.tau", "must be in (0, 1]")
    _count(cfg, path, "replay.size", 1)
    _need(
        cfg["replay"]["size"] >= o["batch_size"],
        path,
        "replay.size",
        "must be at least optim.batch_size",
    )
    for key in ("every_episodes", "keep"):
        _count(cfg, path, f"checkpoint.{key}", 1)
    tr = cfg["train_reward"]
    _need(
        tr["kind"] in ("task", "precision"),
        path,
        "train_reward.kind",
        "must be 'task' or 'precision'",
    )
    for key in ("weight", "scale_m", "cap_m"):
        _need(tr[key] > 0, path, f"train_reward.{key}", f"must be positive, got {tr[key]!r}")


def _is_float_text(text: str) -> bool:
    try:
        return math.isfinite(float(text))
    except ValueError:
        return False


def check_config(cfg: dict, path: str) -> None:
    """Raises :class:`ConfigError` naming ``path`` and the key of the first impossible value."""
    _check_finite(cfg, path, "")
    _check_tasks_and_network(cfg, path)
    _check_collector_and_optim(cfg, path)
    try:
        action_map(cfg, 1.0)
    except ValueError as e:
        raise ConfigError(f"{path}: [action] {e}") from None
    _need(
        cfg["action"]["kd_s2"] == 0 or cfg["features"]["disturbance_tau_s"] > 0,
        path,
        "action.kd_s2",
        "needs features.disturbance_tau_s > 0 (the estimate it feeds forward)",
    )


def action_map(cfg: dict, action_bound_m: float) -> ActionMap:
    """The config's action map for a task with this action bound (m)."""
    a = cfg["action"]
    u_scale = float(a["u_scale_m"]) or float(action_bound_m)
    return ActionMap(
        action_bound_m=float(action_bound_m),
        u_scale_m=u_scale,
        rescale=bool(a["rescale"]),
        rescale_z=bool(a["rescale_z"]),
        radius_m=float(a["radius_m"]),
        min_scale=float(a["min_scale"]),
        prior=a["prior"],
        prior_fraction=float(a["prior_fraction"]),
        kp=float(a["kp"]),
        kv=float(a["kv"]),
        kz=float(a["kz"]),
        kvz=float(a["kvz"]),
        kd_s2=float(a["kd_s2"]),
        gate_height_m=float(a["gate_height_m"]),
        gate_error_m=float(a["gate_error_m"]),
        gate_width_m=float(a["gate_width_m"]),
    )


def actor_hidden(cfg: dict) -> list[int]:
    """The actor's hidden layer sizes ([] : a linear actor)."""
    return list(cfg["network"].get("actor_hidden", cfg["network"]["hidden"]))


class RunFolderError(ValueError):
    """A run folder that belongs to another run (different config or seed), or a folder of
    files that are not a run's.
    """


#: the file that makes a folder a run folder: the resolved config, seed and command
RUN_CONFIG = "config.json"


def check_run_folder(folder: str | os.PathLike, cfg: dict, seed: int) -> None:
    """Checks, before any work, that training ``cfg`` with ``seed`` may write into ``folder``.

    An absent or empty folder starts a run; a run folder (one with ``config.json``) resumes when
    it records the same config and seed. A config recorded before a key existed compares as
    :func:`with_defaults` reads it (the values that reproduce it), so such a run resumes.

    Raises:
        RunFolderError: when the folder holds files but no ``config.json`` (the files named), its
            ``config.json`` is not a run's record, or it records another config or seed (the
            differing keys named).
    """
    folder = Path(folder)
    if not folder.is_dir():
        return
    cfg_path = folder / RUN_CONFIG
    if not cfg_path.exists():
        held = sorted(p.name for p in folder.iterdir())
        if held:
            shown = ", ".join(held[:4]) + (", ..." if len(held) > 4 else "")
            raise RunFolderError(
                f"{folder}: not a crazyland run folder (no {RUN_CONFIG}) and not empty "
                f"(holds {shown}); training would overwrite its files: give a new or empty -o"
            )
        return
    try:
        old = json.loads(cfg_path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as e:
        raise RunFolderError(
            f"{cfg_path}: not a run's record ({e}); give another -o, or remove the folder to "
            "start again"
        ) from None
    if not isinstance(old, dict):
        raise RunFolderError(
            f"{cfg_path}: not a run's record (a JSON {type(old).__name__}, not an object); "
            "give another -o, or remove the folder to start again"
        )
    identity = {"config": cfg, "seed": int(seed)}
    recorded = old.get("config")
    recorded = with_defaults(recorded) if isinstance(recorded, dict) else {}
    if {"config": recorded, "seed": old.get("seed")} != identity:
        differ = config_differences(recorded, cfg)
        differ += ["seed"] if old.get("seed") != int(seed) else []
        shown = ", ".join(differ[:6]) + (", ..." if len(differ) > 6 else "")
        raise RunFolderError(
            f"{folder}: this run folder was started with another config or "
            f"seed (differs: {shown or 'config'}); give another -o or the same arguments"
        )


@dataclass(frozen=True)
class Budget:
    """The training budget: episodes or frames (None or 0: no limit of that kind)."""

    episodes: int | None
    frames: int | None

    @property
    def total(self) -> int:
        """The progress bar's total: episodes if budgeted, else frames."""
        return self.episodes or self.frames

    def done(self, counters: dict) -> int:
        """How much of :attr:`total` the counters have used."""
        return counters["episodes"] if self.episodes else counters["frames"]

    def left(self, counters: dict) -> bool:
        """Whether the counters are still under the budget."""
        return not (
            (self.episodes and counters["episodes"] >= self.episodes)
            or (self.frames and counters["frames"] >= self.frames)
        )


def make_budget(cfg: dict, episodes: int | None, frames: int | None) -> Budget:
    """The budget: the arguments, or with neither the config's ``collector`` budget.

    Raises:
        ConfigError: when there is no budget at all.
    """
    if episodes is None and frames is None:
        episodes = int(cfg["collector"]["episodes"]) or None
        frames = int(cfg["collector"]["frames"]) or None
    if not episodes and not frames:
        raise ConfigError(
            "no budget: set collector.episodes or collector.frames, or give --episodes or --frames"
        )
    return Budget(episodes, frames)
