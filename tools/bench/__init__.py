"""Speed and training results as records with provenance, and diagnostics of the physics solver.

``results``: a ``legged_lab.bench`` output as a row (``bench_row``), rows merged into an experiment's
list (``merge_rows``), mjlab against ours (``mjlab_comparison``), one section of a results file
(``update_section``). ``training``: a training summary's headline figures (``training_result``) and
multi-GPU scaling (``scaling``, ``fold_scaling``). ``solver``: the solver's iterations along a rollout
(``solver_work``) and what a cap on them changes (``record_states``, ``step_once``, ``cap_effect``).
The experiments that use them: ``experiments/bench``, ``experiments/velocity``, ``experiments/multigpu``.
"""

from .results import bench_row, file_date, git_commit, merge_rows, mjlab_comparison, update_section
from .solver import cap_effect, gaussian_actions, physics_hook, record_states, solver_work, step_once
from .training import fold_scaling, load_summary, scaling, training_result

__all__ = ["bench_row", "cap_effect", "file_date", "fold_scaling", "gaussian_actions", "git_commit", "load_summary",
           "merge_rows", "mjlab_comparison", "physics_hook", "record_states", "scaling", "solver_work", "step_once",
           "training_result", "update_section"]
