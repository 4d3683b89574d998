"""Export a policy to ONNX with the metadata of ``docs/formats/policy.md`` (format version 1).

The file is self-describing: deployment code and evaluation scripts that are not ours read
it, so :func:`export_policy_onnx` refuses to write a file whose metadata is incomplete or
inconsistent (a missing key, a per-joint list of the wrong length, observation terms that do
not add up to ``obs_dim``, ...).

Graph: one input ``obs`` float32 (batch, obs_dim), normalization inside the graph; one output
``actions`` float32 (batch, num_joints), the deterministic action; opset >= 17; runs in
onnxruntime on CPU.

Metadata (ONNX ``metadata_props``): every value a string; strings are stored as they are,
everything else as JSON. ``legged_lab.format_version`` is always ``"1"``.
"""

from __future__ import annotations

import copy
import io
import json
import math
import os
import warnings
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

import numpy as np

__all__ = [
    "FORMAT_VERSION",
    "REQUIRED_KEYS",
    "ACTUATOR_KEY",
    "actuator_metadata",
    "export_policy_onnx",
    "read_policy_metadata",
    "load_onnx_policy",
    "OnnxPolicy",
]

FORMAT_VERSION = "1"
FORMAT_KEY = "legged_lab.format_version"
#: Keys every policy file carries (policy.md, "Metadata").
REQUIRED_KEYS = (
    "robot",
    "task",
    "joint_names",
    "default_joint_pos",
    "kp",
    "kd",
    "torque_limit",
    "action_scale",
    "action",
    "control_dt",
    "physics_dt",
    "observation",
    "commands",
)
#: Lists with one entry per joint, in ``joint_names`` order.
PER_JOINT_KEYS = ("default_joint_pos", "kp", "kd", "torque_limit")
#: Keys whose values are plain strings in the file; every other known key is JSON.
STRING_KEYS = ("robot", "task", FORMAT_KEY)
FLOAT_KEYS = ("control_dt", "physics_dt")
#: Observation terms whose meaning (and so dimension) policy.md fixes; "n" = number of joints.
RESERVED_TERMS = {
    "base_lin_vel": 3,
    "base_ang_vel": 3,
    "projected_gravity": 3,
    "base_height": 1,
    "velocity_command": 3,
    "joint_pos_rel": "n",
    "joint_pos": "n",
    "joint_vel": "n",
    "last_action": "n",
    "gait_phase": 2,
}


#: Optional key: the torque limit law training applied (policy.md, "Actuator").
ACTUATOR_KEY = "actuator"
ACTUATOR_TYPES = ("dc_motor", "ideal_pd")
#: actuator_metadata's per-joint lists and the JointActuator parameters they come from.
_ACTUATOR_LISTS = {"torque_limit_Nm": "torque_limit", "stall_torque_Nm": "stall_torque",
                   "no_load_speed_rad_per_s": "no_load_speed"}


def actuator_metadata(params: Mapping[str, Any], actuator_type: str) -> dict[str, Any]:
    """The ``actuator`` entry: the torque limit that training's actuator applied, per joint.

    Training clips the PD torque to ``min(torque_limit, torque_speed_limit(qd, stall_torque,
    no_load_speed))`` (``legged_lab.actuators``); this exports those three parameters, so that a
    deployment or another simulator applies the same limit. An infinite no-load speed (no
    torque-speed line, as ``ideal_pd`` has) is written as ``null``.

    Args:
        params: the JointActuator's parameters, e.g. ``env.actuator.params``: 'torque_limit' (N·m),
            'stall_torque' (N·m) and 'no_load_speed' (rad/s), each (num_worlds, J) or (J,); world 0
            is taken (domain randomization leaves these three alone).
        actuator_type: the env's ``actuator.type``, "dc_motor" or "ideal_pd".

    Returns:
        ``{"actuator": {"type": ..., "torque_limit_Nm": [J], "stall_torque_Nm": [J],
        "no_load_speed_rad_per_s": [J]}}``, to merge into the metadata.
    """
    if actuator_type not in ACTUATOR_TYPES:
        raise ValueError(f"actuator_type must be one of {ACTUATOR_TYPES}, got {actuator_type!r}")
    entry: dict[str, Any] = {"type": actuator_type}
    for key, name in _ACTUATOR_LISTS.items():
        row = np.asarray(_plain(params[name]), dtype=np.float64)
        row = row.reshape(-1, row.shape[-1])[0] if row.ndim else row.reshape(1)
        entry[key] = [None if math.isinf(v) and v > 0 else float(v) for v in row.tolist()]
    return {ACTUATOR_KEY: entry}


def _check_actuator(entry: Any, n: int) -> None:
    where = f"policy metadata '{ACTUATOR_KEY}'"
    if not isinstance(entry, dict) or entry.get("type") not in ACTUATOR_TYPES:
        raise ValueError(f"{where} must be an object with 'type' one of {ACTUATOR_TYPES}")
    for key in _ACTUATOR_LISTS:
        value = entry.get(key)
        if key == "no_load_speed_rad_per_s" and isinstance(value, list):
            value = [1.0 if v is None else v for v in value]  # null: no torque-speed line
        _check_number_list(f"{ACTUATOR_KEY}.{key}", value, n, "N·m" if key.endswith("Nm") else "rad/s or null")
        if any(v <= 0 for v in value):
            raise ValueError(f"{where} '{key}' has an entry <= 0; expected positive values")


def _plain(value: Any) -> Any:
    """NumPy / torch values -> plain Python, recursively, so that json.dumps accepts them."""
    if hasattr(value, "detach") and hasattr(value, "cpu"):  # torch.Tensor, without importing torch
        value = value.detach().cpu().numpy()
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, Mapping):
        return {str(k): _plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    return value


def _is_number(v: Any) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)


def _check_number_list(key: str, value: Any, n: int, what: str) -> None:
    if not isinstance(value, list):
        raise ValueError(f"policy metadata '{key}' must be a list of {n} numbers ({what})")
    if len(value) != n:
        raise ValueError(f"policy metadata '{key}' has {len(value)} entries but 'joint_names' has {n}")
    for i, v in enumerate(value):
        if not _is_number(v):
            raise ValueError(f"policy metadata '{key}'[{i}] is {v!r}; expected a finite number")


def _seconds(key: str, value: Any) -> float:
    """control_dt / physics_dt: a positive number of seconds, given as a number or string."""
    try:
        s = float(value) if isinstance(value, str) else value
    except ValueError:
        s = None
    if not _is_number(s) or s <= 0:
        raise ValueError(f"policy metadata '{key}' is {value!r}; expected seconds > 0")
    return float(s)


def validate_metadata(metadata: Mapping[str, Any], obs_dim: int, num_actions: int) -> dict:
    """Check metadata against policy.md; return it with plain-Python values.

    Args:
        metadata: the keys of policy.md (and optionally more).
        obs_dim: the policy's input size; the observation terms' dims must add up to it.
        num_actions: the policy's output size; must equal ``len(joint_names)``.

    Raises:
        ValueError: naming the key that is missing or wrong.
    """
    if not isinstance(metadata, Mapping):
        raise ValueError(f"policy metadata must be a dict, got {type(metadata).__name__}")
    md = {str(k): _plain(v) for k, v in metadata.items()}
    for key in REQUIRED_KEYS:
        if key not in md:
            raise ValueError(f"policy metadata is missing required key '{key}'")
    for key in ("robot", "task"):
        if not isinstance(md[key], str) or not md[key]:
            raise ValueError(f"policy metadata '{key}' must be a non-empty string")

    names = md["joint_names"]
    if (
        not isinstance(names, list)
        or not names
        or not all(isinstance(n, str) and n for n in names)
        or len(set(names)) != len(names)
    ):
        raise ValueError("policy metadata 'joint_names' must be a non-empty list of unique names")
    n = len(names)
    if n != num_actions:
        raise ValueError(
            f"policy metadata 'joint_names' lists {n} joints but the policy outputs {num_actions} actions"
        )
    units = {"default_joint_pos": "rad", "kp": "N·m/rad", "kd": "N·m·s/rad", "torque_limit": "N·m"}
    for key in PER_JOINT_KEYS:
        _check_number_list(key, md[key], n, units[key])
    scale = md["action_scale"]
    if isinstance(scale, list):
        _check_number_list("action_scale", scale, n, "unitless")
    elif not _is_number(scale):
        raise ValueError(f"policy metadata 'action_scale' is {scale!r}; expected a number or list")

    action = md["action"]
    if not isinstance(action, dict) or not isinstance(action.get("type"), str):
        raise ValueError(
            "policy metadata 'action' must be an object with a 'type', e.g. "
            '{"type": "joint_pos_residual"}'
        )
    for key in FLOAT_KEYS:
        _seconds(key, md[key])

    if ACTUATOR_KEY in md:
        _check_actuator(md[ACTUATOR_KEY], n)
    _check_observation_terms(md["observation"], n, obs_dim)
    try:
        json.dumps(md["commands"], allow_nan=False)
    except (TypeError, ValueError) as e:
        raise ValueError(f"policy metadata 'commands' is not JSON-serializable: {e}") from None
    return md


def _check_observation_terms(terms: Any, num_joints: int, obs_dim: int) -> None:
    """The 'observation' entry of policy.md: terms with name, dim and scale whose dims add up to ``obs_dim``."""
    n = num_joints
    if not isinstance(terms, list) or not terms:
        raise ValueError("policy metadata 'observation' must be a non-empty list of terms")
    total = 0
    for i, term in enumerate(terms):
        where = f"policy metadata 'observation'[{i}]"
        if not isinstance(term, dict):
            raise ValueError(f"{where} must be an object with name, dim, scale")
        for field in ("name", "dim", "scale"):
            if field not in term:
                raise ValueError(f"{where} is missing '{field}'")
        name, dim = term["name"], term["dim"]
        if not isinstance(name, str) or not name:
            raise ValueError(f"{where} 'name' must be a non-empty string")
        if not isinstance(dim, int) or isinstance(dim, bool) or dim <= 0:
            raise ValueError(f"{where} ('{name}') 'dim' is {dim!r}; expected a positive integer")
        want = RESERVED_TERMS.get(name)
        if want is not None and dim != (n if want == "n" else want):
            raise ValueError(
                f"{where}: term '{name}' has a meaning fixed by policy.md and dim "
                f"{n if want == 'n' else want}, got {dim}"
            )
        scale = term["scale"]
        if isinstance(scale, list):
            if len(scale) != dim or not all(_is_number(s) for s in scale):
                raise ValueError(f"{where} ('{name}') 'scale' must be a number or {dim} numbers")
        elif not _is_number(scale):
            raise ValueError(f"{where} ('{name}') 'scale' is {scale!r}; expected a number")
        total += dim
    if total != obs_dim:
        raise ValueError(f"policy metadata 'observation' terms add up to {total} but obs_dim is {obs_dim}")


def _encode_props(md: Mapping[str, Any]) -> dict[str, str]:
    """Metadata values -> strings: strings as they are, everything else as JSON."""
    props = {}
    for key, value in md.items():
        if isinstance(value, str):
            props[key] = value
        else:
            try:
                props[key] = json.dumps(value, allow_nan=False)
            except (TypeError, ValueError) as e:
                raise ValueError(f"policy metadata '{key}' is not JSON-serializable: {e}") from None
    props[FORMAT_KEY] = FORMAT_VERSION
    return props


def export_policy_onnx(
    policy: Any,
    obs_dim: int,
    path: str | os.PathLike,
    metadata: Mapping[str, Any],
    opset: int = 17,
) -> None:
    """Write ``policy`` to ``path`` as an ONNX file with policy.md metadata.

    Args:
        policy: torch.nn.Module mapping obs (B, obs_dim) float32 -> actions (B, num_joints),
            normalization included. It is not modified: a CPU copy in eval mode is exported.
        obs_dim: the observation size.
        path: the file to write. A previous legged_lab export there is replaced, atomically
            (temporary file in the same folder, then os.replace), so a reader never sees half
            a file; if anything fails, the existing file is left as it was. Any other existing
            file is not touched: FileExistsError.
        metadata: the keys of policy.md; more keys are allowed. Non-string values are stored
            as JSON, strings as they are.
        opset: ONNX opset, >= 17.

    Raises:
        ValueError: metadata incomplete or inconsistent with the policy, or opset < 17.
    """
    import onnx
    import torch

    if int(opset) < 17:
        raise ValueError(f"opset must be >= 17 (policy.md), got {opset}")
    obs_dim = int(obs_dim)
    if obs_dim <= 0:
        raise ValueError(f"obs_dim must be positive, got {obs_dim}")

    # Export a CPU copy: the training module may live on a GPU and must keep its mode.
    module = copy.deepcopy(policy).to("cpu").eval()
    dummy = torch.zeros(1, obs_dim, dtype=torch.float32)
    with torch.no_grad():
        try:
            out = module(dummy)
        except Exception as e:
            raise ValueError(
                f"policy(obs) failed for obs of shape (1, {obs_dim}): {type(e).__name__}: {e}"
            ) from e
    if not isinstance(out, torch.Tensor) or out.dim() != 2 or out.shape[0] != 1:
        raise ValueError(
            "policy(obs) must return one tensor of shape (batch, num_joints), got "
            f"{type(out).__name__} {tuple(getattr(out, 'shape', ()))}"
        )
    if out.dtype != torch.float32:
        raise ValueError(f"policy(obs) must return float32 actions, got {out.dtype}")
    md = validate_metadata(metadata, obs_dim, int(out.shape[1]))
    props = _encode_props(md)

    buf = io.BytesIO()
    with warnings.catch_warnings():
        # The TorchScript exporter is deprecated in favour of the torch.export one, which is
        # ~10x slower and noisy for a small MLP; this runs at every checkpoint save.
        warnings.simplefilter("ignore", DeprecationWarning)
        warnings.filterwarnings("ignore", category=torch.jit.TracerWarning)
        torch.onnx.export(
            module,
            (dummy,),
            buf,
            input_names=["obs"],
            output_names=["actions"],
            dynamic_axes={"obs": {0: "batch"}, "actions": {0: "batch"}},
            opset_version=int(opset),
            do_constant_folding=True,
            dynamo=False,
        )
    model = onnx.load_from_string(buf.getvalue())
    del model.metadata_props[:]
    for key, value in props.items():
        entry = model.metadata_props.add()
        entry.key, entry.value = key, value
    onnx.checker.check_model(model)

    _replace_export(Path(path), model.SerializeToString())


def _replace_export(final: Path, data: bytes) -> None:
    """Write ``data`` to ``final`` through a temporary file and ``os.replace``, refusing to
    overwrite a file that is not a previous legged_lab export."""
    if final.exists() and not _is_our_export(final):
        # Replacing our own previous export (every checkpoint save) is expected; replacing
        # some other file that happens to sit at this path is not.
        raise FileExistsError(f"{final} exists and is not a legged_lab policy export; not overwriting it")
    tmp = final.with_name(f".{final.name}.tmp-{os.getpid()}")
    try:
        with open(tmp, "wb") as f:
            f.write(data)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, final)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise


def _is_our_export(path: Path) -> bool:
    """True if path is an ONNX file carrying our format-version key."""
    import onnx

    try:
        model = onnx.load(str(path), load_external_data=False)
    except Exception:
        return False
    return any(p.key == FORMAT_KEY for p in model.metadata_props)


def _decode_props(path: str, props: Mapping[str, str]) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for key, text in props.items():
        if key in STRING_KEYS:
            out[key] = text
        elif key in FLOAT_KEYS:
            out[key] = _seconds(key, text)
        elif key in REQUIRED_KEYS:
            try:
                out[key] = json.loads(text)
            except ValueError:
                raise ValueError(f"{path}: policy metadata '{key}' is not valid JSON") from None
        else:
            # Extra keys: stored as-is if they were strings, JSON otherwise; we cannot know
            # which, so JSON that parses is parsed and anything else stays a string.
            try:
                out[key] = json.loads(text)
            except ValueError:
                out[key] = text
    return out


def read_policy_metadata(path: str | os.PathLike) -> dict[str, Any]:
    """Read the policy.md metadata of an exported policy.

    Returns:
        {key: value}: JSON values parsed back (lists, dicts, numbers), ``control_dt`` and
        ``physics_dt`` as float seconds, ``robot``, ``task`` and
        ``legged_lab.format_version`` as strings.

    Raises:
        ValueError: not a legged_lab policy file of format version 1, or a required key missing.
    """
    import onnx

    p = str(path)
    try:
        model = onnx.load(p, load_external_data=False)
    except FileNotFoundError:
        raise
    except Exception as e:
        raise ValueError(f"{p}: not a readable ONNX file ({type(e).__name__}: {e})") from None
    props = {e.key: e.value for e in model.metadata_props}
    version = props.get(FORMAT_KEY)
    if version != FORMAT_VERSION:
        raise ValueError(
            f"{p}: '{FORMAT_KEY}' is {version!r}; expected {FORMAT_VERSION!r} (is this a legged_lab policy?)"
        )
    for key in REQUIRED_KEYS:
        if key not in props:
            raise ValueError(f"{p}: policy metadata is missing required key '{key}'")
    return _decode_props(p, props)


class OnnxPolicy:
    """An exported policy run by onnxruntime on CPU.

    Call it with obs (B, obs_dim) or (obs_dim,) array-like; returns float32 actions (B, n) or
    (n,). Attributes: ``obs_dim``, ``num_actions``, ``metadata`` (as read_policy_metadata), and
    ``session`` (the onnxruntime InferenceSession).
    """

    def __init__(self, path: str | os.PathLike):
        import onnxruntime as ort

        self.path = str(path)
        self.metadata = read_policy_metadata(self.path)
        options = ort.SessionOptions()
        options.log_severity_level = 3  # errors only: ORT warns about harmless graph details
        self.session = ort.InferenceSession(
            self.path, sess_options=options, providers=["CPUExecutionProvider"]
        )
        (inp,) = self.session.get_inputs()
        (outp,) = self.session.get_outputs()
        if inp.name != "obs" or outp.name != "actions":
            raise ValueError(
                f"{self.path}: graph has input {inp.name!r} and output {outp.name!r}; "
                "expected 'obs' and 'actions'"
            )
        self.obs_dim = int(inp.shape[1])
        self.num_actions = int(outp.shape[1])

    def __call__(self, obs: Any) -> np.ndarray:
        x = np.ascontiguousarray(obs, dtype=np.float32)
        single = x.ndim == 1
        if single:
            x = x[None]
        if x.ndim != 2 or x.shape[1] != self.obs_dim:
            raise ValueError(
                f"obs has shape {np.shape(obs)}; expected (batch, {self.obs_dim}) or ({self.obs_dim},)"
            )
        (actions,) = self.session.run(["actions"], {"obs": x})
        return actions[0] if single else actions


def load_onnx_policy(path: str | os.PathLike) -> Callable[[np.ndarray], np.ndarray]:
    """Load an exported policy: a callable np (B, obs_dim) float32 -> np (B, n) float32."""
    return OnnxPolicy(path)
