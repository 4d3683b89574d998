"""Model-based reference controller for the quadrupeds (part 1 of MIMOC), and its datasets.

Convex MPC on single-rigid-body dynamics (``srbd``, ``mpc``) over a periodic contact schedule
(``gait``), Raibert footholds and swing trajectories (``swing``), combined into joint torques by
``controller``; ``rollout`` runs it closed loop in plain MuJoCo on the training model and logs the
reference states that ``dataset`` saves and serves (``compact``: a lossless copy of a few fields).
CLI: ``python -m tools.reference``.

Public names (what tasks import; none of them needs the QP solver):
``FIELDS`` (the logged fields), ``dataset_paths``, ``load_dataset``, ``save_dataset``,
``save_compact_dataset``, ``ReferenceDataset``.
"""

from .compact import save as save_compact_dataset
from .dataset import ReferenceDataset
from .dataset import load as load_dataset
from .dataset import paths as dataset_paths
from .dataset import save as save_dataset
from .fields import FIELDS

__all__ = ["FIELDS", "ReferenceDataset", "dataset_paths", "load_dataset", "save_compact_dataset", "save_dataset"]
