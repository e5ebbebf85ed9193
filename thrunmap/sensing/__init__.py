"""Interpreting scans ([Thr98] section 2.1).

One scan in, a robot-centred local grid of P(occupied) out, through the learned sonar network
(``network``, numpy inference), the classic inverse sonar model (``classic``) or the laser beam
model (``laser``), all behind one ``Interpreter`` interface on one ``LocalGrid``
(``local_grid``). Training the network (``thrunmap.sensing.training``) needs torch and the
simulator, so it is not imported here: import it from its module.
"""

from __future__ import annotations

from ..errors import ModelError
from .classic import ClassicSonarModel
from .laser import LaserBeamModel
from .local_grid import Interpreter, LocalGrid, check_ranges
from .network import MODEL_FORMAT, SonarNetwork, default_model_path, sonar_features

__all__ = [
    "MODEL_FORMAT",
    "ClassicSonarModel",
    "Interpreter",
    "LaserBeamModel",
    "LocalGrid",
    "ModelError",
    "SonarNetwork",
    "check_ranges",
    "default_model_path",
    "sonar_features",
]
