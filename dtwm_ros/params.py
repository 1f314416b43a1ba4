"""The predictor node's parameters: names, defaults, descriptions and validation rules.

Pure Python (no rclpy) so the rules are unit-tested without a ROS graph; the node turns each
:class:`ParamSpec` into a declared parameter with a ``ParameterDescriptor`` and runs
:func:`check` in its set-parameters callback, refusing a bad value with the reason.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass
from typing import Any

from dtwm_data import keys
from dtwm_data.frame_size import FRAMES_SIZE_PATTERN
from dtwm_model.network.pipeline_config import PAPER_SAMPLER  # what ``sampler: paper`` runs


@dataclass(frozen=True)
class ParamSpec:
    """One declared parameter."""

    name: str
    """Parameter name (also the YAML key under ``ros__parameters``)."""
    default: Any
    """Default value; its Python type is the parameter's type."""
    description: str
    """What it does (shown by ``ros2 param describe``)."""
    low: float | None = None
    """Inclusive lower bound for numbers."""
    high: float | None = None
    """Inclusive upper bound for numbers."""
    choices: tuple[str, ...] | None = None
    """Allowed strings (or a regular expression in ``pattern``)."""
    pattern: str | None = None
    """Regular expression a string must match in full."""
    max_length: int | None = None
    """Longest string accepted (characters)."""
    read_only: bool = False
    """Fixed at start-up (changing it would need a new model or new subscriptions)."""


PARAMS: tuple[ParamSpec, ...] = (
    ParamSpec("checkpoint", "", "DTWM checkpoint folder; empty = the bundled tiny default",
              read_only=True),
    ParamSpec("transformer_path", "", "Wan2.2-Fun-5B-InP original-format folder (full model)",
              read_only=True),
    ParamSpec("vae_path", "", "Wan2.2_VAE.pth (full model)", read_only=True),
    ParamSpec("text_encoder_path", "", "umt5-xxl folder with tokenizer and encoder (full model)",
              read_only=True),
    ParamSpec("device", "cpu", "torch device: cpu, cuda or cuda:N", pattern=r"cpu|cuda(:\d+)?",
              read_only=True),
    ParamSpec("model_process", True, "run the model in a process of its own (the node's "
              "process then imports no torch, and the model does not wait on the executor for "
              "Python's interpreter lock); false: on a thread of the node's process",
              read_only=True),
    ParamSpec("sampler", "teacher", "teacher: the checkpoint's model with num_inference_steps / "
              "guidance_scale; student: its distilled few-step student (student.safetensors, "
              "`dtwm distill`; guidance folded in, so guidance_scale is not used); paper: the "
              "paper's sampler, 30 steps with guidance 6.0 on the teacher",
              choices=("teacher", "student", "paper")),
    ParamSpec("num_inference_steps", PAPER_SAMPLER["num_inference_steps"],
              "flow-matching Euler steps per prediction", 1, 1000),
    ParamSpec("guidance_scale", PAPER_SAMPLER["guidance_scale"],
              "classifier-free guidance scale (1 = no guidance)", 0.0, 50.0),
    ParamSpec("footprint_sigma", 3.0, "Gaussian footprint width in token cells (paper: 3.0 at "
              "inference, 1.8 in training)", 0.05, 100.0),
    ParamSpec("tactile_scale", 1.0, "the paper's lambda; 0 means no touch anywhere in the "
              "prediction: the tactile pathway off exactly, and the motion layer's hand head its "
              "vision-only twin (refused when the checkpoint has none)", 0.0, 100.0),
    ParamSpec("world_model", "full", "which parts of the world model predict: full (the "
              "transformer on top of the motion forecast, or the checkpoint's own composition), "
              "motion (the motion layer's forecast alone: no transformer, far cheaper) or held "
              "(frame K repeated, the trivial forecast); the self-evaluation reports which ran",
              choices=("full", "motion", "held")),
    ParamSpec("observe_frames", keys.OBSERVE_FRAMES, "observed frames per window (K + 1; the "
              "model is deployed at 13)", keys.OBSERVE_FRAMES, keys.OBSERVE_FRAMES, read_only=True),
    ParamSpec("predict_frames", keys.PREDICT_FRAMES, "predicted frames published per prediction "
              "(the first N of the 36 the model predicts)", 1, keys.PREDICT_FRAMES, read_only=True),
    ParamSpec("sync_tolerance", 0.0, "max |stamp difference| (s) between a frame and the "
              "pressure/joints filling its slot; 0 = half the observed frame period", 0.0, 1.0),
    ParamSpec("prediction_period", 1.0, "seconds of stamp time between prediction starts",
              0.01, 3600.0),
    ParamSpec("task", "", "task name or instruction used until one arrives on `task` (at most "
              f"{keys.MAX_TASK_CHARS} characters, the prompt encoder's cap)",
              max_length=keys.MAX_TASK_CHARS),
    ParamSpec("camera_qos", "parameters", "camera subscription QoS: parameters (reliability "
              "camera_reliability, keep last camera_depth, volatile) or sensor_data (rclpy's "
              "qos_profile_sensor_data: best effort, keep last 5, volatile; for a best-effort "
              "driver run with config/fastdds_camera.xml, see the README)",
              choices=("parameters", "sensor_data"), read_only=True),
    ParamSpec("camera_reliability", "reliable", "camera subscription reliability with "
              "camera_qos parameters (reliable: lossless from reliable publishers such as ros2 "
              "bag play; best_effort: also connects to best-effort publishers)",
              choices=("best_effort", "reliable"), read_only=True),
    ParamSpec("camera_depth", 5, "camera subscription queue depth with camera_qos parameters "
              "(keep last N); 1 loses frames whenever the executor is one period late, and a "
              "window needs 13 consecutive frames", 1, 100, read_only=True),
    ParamSpec("camera_transport", "raw", "raw: sensor_msgs/Image on camera/image_raw; "
              "compressed: sensor_msgs/CompressedImage (jpeg/png) on camera/image_raw/compressed",
              choices=("raw", "compressed"), read_only=True),
    ParamSpec("seed", 0, "random seed of the sampler's initial noise (per prediction)", 0,
              2**31 - 1),
    ParamSpec("autostart", True, "configure and activate at start-up (no lifecycle manager "
              "needed); false: wait in 'unconfigured' for ~/change_state", read_only=True),
    ParamSpec("frames_mode", "burst", "burst: the predicted frames go out at once (planners); "
              "paced: released one camera period apart (image viewers)",
              choices=("burst", "paced")),
    ParamSpec("frames_size", "checkpoint", "checkpoint: predicted frames at the size the "
              "checkpoint names (144x192 for the bundled model), else the model resolution; model: "
              "at the model resolution (96x128 for the bundled model; least time); camera: at the "
              "camera's resolution; HxW: at that size. Above the model resolution an anchored model "
              "keeps frame K's detail and adds the predicted change and motion (other models are "
              "published at the model resolution)", pattern=FRAMES_SIZE_PATTERN),
    ParamSpec("clean_period", 5.0, "seconds of clean input after which a WARN returns to OK",
              0.1, 3600.0),
    ParamSpec("input_timeout", 1.0, "seconds of stamp or wall time without a message after "
              "which an input stream is reported silent", 0.05, 3600.0),
    ParamSpec("num_samples", 1, "samples per window (different noise, one batched forward); "
              "above 1 the spread is published (dtwm/prediction_spread, position_spread_px)",
              1, 16),
    ParamSpec("self_evaluation", True, "score each prediction against the camera frames it "
              "predicted, and frame K held, off the prediction path (dtwm/self_evaluation)"),
    ParamSpec("self_evaluation_window", 30.0, "seconds of stamp time the running "
              "self-evaluation figures are over", 1.0, 3600.0),
    ParamSpec("self_evaluation_max_pending", 4, "most predictions waiting for their frames "
              "or to be scored (14 MiB each once complete); beyond it the oldest is dropped and "
              "counted. 1 s apart, 1-2 wait at a time: raise it for a shorter prediction_period",
              1, 64),
    ParamSpec("self_evaluation_cpu_share", 0.15, "most of one core the scoring may take on "
              "average (its measured CPU per prediction, score_cpu_ms): predictions beyond it are skipped on "
              "arrival and counted (dropped/budget); 1 = score every one it can", 0.01, 1.0),
)
SPECS = {p.name: p for p in PARAMS}


def check(name: str, value: Any) -> str | None:
    """None when ``value`` is acceptable for parameter ``name``, else the reason it is not."""
    spec = SPECS.get(name)
    if spec is None:
        return None  # not ours (e.g. use_sim_time)
    kind = type(spec.default)
    if kind is float and isinstance(value, int) and not isinstance(value, bool):
        value = float(value)
    if not isinstance(value, kind) or isinstance(value, bool) != isinstance(spec.default, bool):
        return f"{name} must be of type {kind.__name__}, got {type(value).__name__}"
    if kind in (int, float):
        if kind is float and not math.isfinite(value):
            return f"{name} must be finite, got {value}"
        if spec.low is not None and value < spec.low:
            return f"{name} must be >= {spec.low}, got {value}"
        if spec.high is not None and value > spec.high:
            return f"{name} must be <= {spec.high}, got {value}"
    if spec.choices is not None and value not in spec.choices:
        return f"{name} must be one of {list(spec.choices)}, got {value!r}"
    if spec.max_length is not None and len(value) > spec.max_length:
        return (f"{name} must be at most {spec.max_length} characters, got {len(value)}: "
                "refused, the previous value is kept")
    if spec.pattern is not None and not re.fullmatch(spec.pattern, value):
        return f"{name} must match {spec.pattern!r}, got {value!r}"
    return None


def coerce(name: str, value: Any) -> Any:
    """An integer given for a float parameter (``-p guidance_scale:=6``) as that float; any
    other value unchanged (``check`` then judges it)."""
    spec = SPECS.get(name)
    if (spec is not None and isinstance(spec.default, float) and isinstance(value, int)
            and not isinstance(value, bool)):
        return float(value)
    return value


def defaults() -> dict[str, Any]:
    """``{name: default}`` for every parameter."""
    return {p.name: p.default for p in PARAMS}


def help_text() -> str:
    """The parameter table printed by ``predictor --help``."""
    lines = []
    for p in PARAMS:
        bounds = ""
        if p.low is not None or p.high is not None:
            bounds = f" [{p.low}, {p.high}]"
        if p.choices:
            bounds = f" {{{', '.join(p.choices)}}}"
        ro = " (read-only)" if p.read_only else ""
        lines.append(f"  {p.name} = {p.default!r}{bounds}{ro}\n      {p.description}")
    return "\n".join(lines)


SAMPLER_PARAMS = ("num_inference_steps", "guidance_scale", "footprint_sigma", "tactile_scale", "world_model")
"""Parameters passed to ``Predictor.configure`` (a change re-configures the predictor and cancels a
running prediction)."""


def predictor_settings(cfg: dict[str, Any]) -> dict[str, Any]:
    """``Predictor.configure`` arguments of the node's sampler parameters (``sampler`` picks the
    weights; ``paper`` overrides the step count and guidance)."""
    out = {k: cfg[k] for k in SAMPLER_PARAMS}
    mode = cfg.get("sampler", "teacher")
    out["weights"] = "student" if mode == "student" else "teacher"
    if mode == "paper":
        out.update(PAPER_SAMPLER)
    return out


def checkpoint_defaults(checkpoint: str) -> dict[str, Any]:
    """Defaults of the sampler parameters: the checkpoint's own settings
    (``dtwm_model.checkpoint.sampler_defaults``; empty = the bundled checkpoint).

    A checkpoint knows how it should be sampled (the full preset: the paper's 30 steps, guidance
    6.0, footprint 3.0, lambda 1; the bundled tiny model: guidance 1.0), so those values are the
    node's defaults; ``-p``/``--params-file`` still override them. Unreadable config -> {} (the
    contract's defaults apply and the model thread reports the load error); a value outside a
    parameter's range is left out.
    """
    from dtwm_model.checkpoint import sampler_defaults

    try:
        out = sampler_defaults(checkpoint or None)
    except (OSError, ValueError):
        return {}
    return {k: v for k, v in out.items() if check(k, v) is None}
