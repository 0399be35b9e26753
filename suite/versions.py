"""The versions of the software a result is made with (recorded in every result file)."""

from __future__ import annotations

from importlib import metadata

import mujoco
import numpy as np


def software_versions() -> dict[str, str]:
    """The installed versions of crazyland, MuJoCo, dm_control and numpy."""

    def version(dist: str) -> str:
        try:
            return metadata.version(dist)
        except metadata.PackageNotFoundError:  # pragma: no cover - a bare checkout
            return "unknown"

    return {
        "crazyland": version("crazyland"),
        "mujoco": mujoco.__version__,
        "dm_control": version("dm-control"),
        "numpy": np.__version__,
    }
