"""The effect catalogue and how each effect reaches the model and the actuator.

- ``catalogue``: ``EFFECT_TYPES`` (every effect type of the calibrator contract: parameters, SI
  units, valid values, where it acts) and ``validate_effects``;
- ``params``: ``ModelParams`` (a model's absolute parameters) and the conversions between contract
  effects, flat value vectors and ``ModelParams``;
- ``model``: the model-level effects in an ``MjSpec`` or in a ``Simulation``'s per-world fields;
- ``actuator``: the actuator-level effects in a ``JointActuator``;
- ``correction``: the discovered torque correction, the one law of the effect types the calibrator
  finds outside the table.
"""

from legged_lab.effects.actuator import actuator_effects, apply_actuator_effects, write_actuator_params
from legged_lab.effects.catalogue import (
    ACTUATOR_TYPES,
    EFFECT_TYPES,
    MODEL_TYPES,
    CalibrationError,
    EffectType,
    Param,
    validate_effects,
)
from legged_lab.effects.correction import (
    N_TERMS,
    REFERENCE_KEY,
    TERM_KEYS,
    TERMS,
    correction_features,
    correction_text,
    is_torque_correction,
)
from legged_lab.effects.model import WorldModelFields, apply_model_effects, foot_geom_ids, payload_inertial
from legged_lab.effects.params import (
    ModelParams,
    apply,
    apply_contract,
    apply_correction,
    from_contract,
    nominal_params,
    to_contract,
)

__all__ = ["ACTUATOR_TYPES", "EFFECT_TYPES", "MODEL_TYPES", "N_TERMS", "REFERENCE_KEY", "TERMS", "TERM_KEYS",
           "CalibrationError", "EffectType", "ModelParams", "Param", "WorldModelFields", "actuator_effects", "apply",
           "apply_actuator_effects", "apply_contract", "apply_correction", "apply_model_effects",
           "correction_features", "correction_text", "foot_geom_ids", "from_contract", "is_torque_correction",
           "nominal_params", "payload_inertial", "to_contract", "validate_effects", "write_actuator_params"]
