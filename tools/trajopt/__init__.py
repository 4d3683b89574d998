"""Kino-dynamic jump planning (CasADi + IPOPT) for quadrupeds, checked by a MuJoCo rollout.

Modules: ``command`` (the 5-parameter jump command and the obstacle / landing-zone geometry),
``model`` (Pinocchio model from the corrected MuJoCo model, CasADi kinematics), ``schedule``
(contact schedule and node timing), ``heuristic`` (reference and initial guess from a command),
``problem`` (direct transcription), ``solve`` (build once, solve many), ``simulate`` (MuJoCo
tracking rollout and the success check). CLI: ``python -m tools.trajopt``.
"""
