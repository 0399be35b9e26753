"""Loads the crazyland.quadrotor MuJoCo engine plugin and names its plugin_state layout.

The plugin is C (suite/csrc/quadrotor.c), built with the package as the extension module
``suite._quadrotor``; importing that module registers the plugin with MuJoCo. The layout
constants below come from the compiled module itself, so Python and C cannot disagree.
"""

from __future__ import annotations

import mujoco  # noqa: F401  (libmujoco must be loaded before the plugin binds to it)

try:
    from suite import _quadrotor as _q
except ImportError as e:  # pragma: no cover - only on a broken install
    raise ImportError(
        "the crazyland.quadrotor MuJoCo plugin (suite._quadrotor) is not built: "
        "reinstall the package (`make install` or `pip install -e .`), which compiles "
        f"suite/csrc/quadrotor.c ({e})"
    ) from e

PLUGIN_NAME: str = _q.PLUGIN_NAME
QS_DRAG: int = _q.QS_DRAG  # 3, drag force applied in the last substep, world, N
QS_WIND: int = _q.QS_WIND  # 3, wind at the centre of mass in the last substep, world, m/s
QS_GROUND: int = _q.QS_GROUND  # 3, total ground-effect force in the last substep, world, N
QS_POWER: int = _q.QS_POWER  # 1, rotor shaft power in the last substep, W
QS_ENERGY: int = _q.QS_ENERGY  # 1, integrated rotor shaft energy since reset, J
QS_STEADY: int = _q.QS_STEADY  # 3, steady wind, world, m/s (input)
QS_NVORTEX: int = _q.QS_NVORTEX  # 1, number of active vortices (input)
QS_VBAT: int = _q.QS_VBAT  # 1, battery voltage under load in the last substep, V (0: none)
QS_VORTEX: int = _q.QS_VORTEX  # vortex table start (input)
QS_VORTEX_SIZE: int = _q.QS_VORTEX_SIZE  # per vortex: c0 (3, m), drift (3, m/s), r (m), a (1/s)


def ensure_registered() -> None:
    """The plugin registers on import of this module; kept as an explicit call site."""
    return None


def max_vortices(model: mujoco.MjModel, instance: int = 0) -> int:
    return (int(model.plugin_statenum[instance]) - QS_VORTEX) // QS_VORTEX_SIZE


def write_wind(state, vortices, capacity: int, steady_m_s=None) -> None:
    """Write an episode's vortices (and optionally the steady wind, m/s world) into one
    instance's plugin_state slice ``state`` (a 1-D view starting at its address).
    """
    if vortices.count > capacity:
        raise ValueError(f"{vortices.count} vortices exceed the plugin's capacity {capacity}")
    state[QS_NVORTEX] = vortices.count
    for k in range(vortices.count):
        start = QS_VORTEX + QS_VORTEX_SIZE * k
        row = state[start : start + QS_VORTEX_SIZE]
        row[0:3] = vortices.centers0_m[k]
        row[3:6] = vortices.drift_m_s[k]
        row[6] = vortices.radii_m[k]
        row[7] = vortices.signs[k] * vortices.w_max
    if steady_m_s is not None:
        state[QS_STEADY : QS_STEADY + 3] = steady_m_s
