"""Supervised warm start for the jump optimizer (``tools.trajopt``).

Modules: ``sampling`` (uniform jump commands, seeded), ``encoding`` (a trajectory as one flat
vector and back), ``dataset`` (sample, optimize, verify in MuJoCo, keep the successes; worker
processes, a progress bar, resumable shards), ``network`` (MLP 5 -> trajectory with the input and
output normalization stored in the checkpoint), ``evaluate`` (the four setups: heuristic-initialized
optimization, network-initialized optimization, network-initialized tracking optimization, network
output used directly), ``compare`` (two evaluations row by row). CLI: ``python -m tools.warmstart
generate|train|duals|evaluate|verify|refine|export|compare ...``.
"""
