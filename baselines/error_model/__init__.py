"""The intrinsic module of Saryazdi et al. (2024): the spherical error model of the drone's
onboard estimate, calibrated from a few flights by pseudoinverse, and its richer extension.

* :mod:`.lattice`   the Fibonacci lattice (Hardin, Michaels and Saff 2016)
* :mod:`.basis`     flight records, the Eq. 2 basis and the richer basis, the collapsed error
                    rate and its O(1) live integrator
* :mod:`.fit`       calibration, Eq. 3-4, by the Moore-Penrose pseudoinverse
* :mod:`.model_file` the error-model JSON (written atomically, read strictly)
* :mod:`.protocol`  the calibration protocol in simulation (M flights per airframe)
* :mod:`.residuals` what the spherical model leaves, and what it correlates with (part 4)

The live-correction agent wrapper is :mod:`baselines.correction`.
"""

from baselines.error_model.basis import (
    BASES,
    Basis,
    ErrorModelError,
    Flight,
    IncrementalCorrection,
    LinearRate,
)
from baselines.error_model.fit import DEFAULT_RCOND, Fit, calibrate, required_flights
from baselines.error_model.lattice import fibonacci_sphere
from baselines.error_model.model_file import ErrorModel, load, save

__all__ = [
    "BASES",
    "DEFAULT_RCOND",
    "Basis",
    "ErrorModel",
    "ErrorModelError",
    "Fit",
    "Flight",
    "IncrementalCorrection",
    "LinearRate",
    "calibrate",
    "fibonacci_sphere",
    "load",
    "required_flights",
    "save",
]
