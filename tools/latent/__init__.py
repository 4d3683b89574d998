"""Latent motion models for legged_lab: motion-window datasets, AE / VAE / VQ-VAE / categorical VAE with a
co-trained categorical prior, a best-of-K planner, training and evaluation (``python -m tools.latent``).

What tasks and experiments use is exported here; the modules behind it are internal.
"""

from tools.latent.data import DataError, load_episodes
from tools.latent.gait_classifier import CLASSIFIER_WINDOW, GaitClassifier, contact_features, contact_windows
from tools.latent.gait_classifier import FEATURES as GAIT_FEATURES
from tools.latent.provenance import git_state, write_provenance
from tools.latent.reference_data import convert as convert_reference_log
from tools.latent.style import STYLE_FEATURES, StyleModel, export_style, save_deflated

__all__ = ["CLASSIFIER_WINDOW", "GAIT_FEATURES", "STYLE_FEATURES", "DataError", "GaitClassifier", "StyleModel",
           "contact_features", "contact_windows", "convert_reference_log", "export_style", "git_state",
           "load_episodes", "save_deflated", "write_provenance"]
