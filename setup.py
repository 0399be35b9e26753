"""Builds the extension suite._quadrotor: the crazyland.quadrotor MuJoCo engine plugin
(suite/csrc/quadrotor.c), the firmware's DSLPID controller (firmware.c) and the CPython
module around them (module.c), sharing suite/csrc/quadrotor.h.

Everything else about the package is declared in pyproject.toml. The plugin is compiled
against the C headers and libmujoco shipped in the `mujoco` wheel (a build requirement);
at run time it binds to the libmujoco that `import mujoco` has already loaded (same soname).
"""

import importlib.util
import os

from setuptools import Extension, setup


def _mujoco_dir() -> str:
    spec = importlib.util.find_spec("mujoco")
    if spec is None or not spec.submodule_search_locations:
        raise RuntimeError("building crazyland needs the 'mujoco' package (a build requirement)")
    return list(spec.submodule_search_locations)[0]


mj = _mujoco_dir()
libs = sorted(f for f in os.listdir(mj) if f.startswith("libmujoco.so"))
if not libs:
    raise RuntimeError(f"no libmujoco shared library in {mj}")

setup(
    ext_modules=[
        Extension(
            "suite._quadrotor",
            sources=[
                "suite/csrc/quadrotor.c",
                "suite/csrc/firmware.c",
                "suite/csrc/module.c",
            ],
            depends=["suite/csrc/quadrotor.h"],
            include_dirs=[os.path.join(mj, "include")],
            library_dirs=[mj],
            libraries=[":" + libs[-1]],
            extra_compile_args=["-O2", "-std=gnu99", "-Wall"],
        )
    ]
)
