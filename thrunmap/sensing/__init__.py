"""Interpreting scans ([Thr98] section 2.1).

One scan in, a robot-centred local grid of P(occupied) out, through the learned sonar network (numpy
inference), the classic inverse sonar model or the laser beam model, all behind one ``Interpreter``
interface (``sensor_model``). Training the network (``thrunmap.sensing.training``) needs torch and
the simulator, so it is not imported here: import it from its module.
"""

from __future__ import annotations

from .sensor_model import (
    MODEL_FORMAT,
    ClassicSonarModel,
    Interpreter,
    LaserBeamModel,
    LocalGrid,
    ModelError,
    SonarNetwork,
    default_model_path,
    sonar_features,
)

__all__ = [
    "MODEL_FORMAT",
    "ClassicSonarModel",
    "Interpreter",
    "LaserBeamModel",
    "LocalGrid",
    "ModelError",
    "SonarNetwork",
    "default_model_path",
    "sonar_features",
]
