"""The predictor node's parameter rules (pure; the node runs them in its set-parameters
callback)."""

from dtwm_model.checkpoint import bundled_checkpoint
from dtwm_ros import params as P


def test_defaults_are_valid_and_match_the_yaml():
    from pathlib import Path

    import yaml

    for name, value in P.defaults().items():
        assert P.check(name, value) is None, name
    doc = yaml.safe_load((Path(__file__).resolve().parents[2] / "config/predictor.yaml").read_text())
    yaml_params = doc["/**"]["ros__parameters"]
    # sampler parameters are left to the checkpoint (commented out in the file)
    assert set(yaml_params) == set(P.defaults()) - set(P.SAMPLER_PARAMS)
    for name, value in yaml_params.items():
        assert P.check(name, value) is None, (name, value)


def test_contract_parameters_are_declared():
    for name in ("checkpoint", "device", "num_inference_steps", "guidance_scale",
                 "footprint_sigma", "tactile_scale", "observe_frames", "predict_frames",
                 "sync_tolerance", "prediction_period", "task"):
        assert name in P.SPECS


def test_bad_values_are_refused_with_a_reason():
    cases = {
        ("num_inference_steps", 0): ">= 1",
        ("num_inference_steps", 2.5): "type int",
        ("guidance_scale", float("nan")): "finite",
        ("footprint_sigma", -1.0): ">= 0.05",
        ("tactile_scale", "x"): "type float",
        ("device", "gpu"): "must match",
        ("camera_reliability", "sometimes"): "one of",
        ("predict_frames", 37): "<= 36",
        ("observe_frames", 12): ">= 13",
        ("prediction_period", 0.0): ">= 0.01",
        ("frames_size", "big"): "must match",
        ("frames_size", "0x256"): "must match",
    }
    for (name, value), fragment in cases.items():
        reason = P.check(name, value)
        assert reason is not None and fragment in reason and name in reason, (name, value, reason)


def test_frames_size_takes_model_camera_or_a_size():
    assert all(P.check("frames_size", v) is None
               for v in ("checkpoint", "model", "camera", "144x192", "480x640"))


def test_ints_are_accepted_for_float_parameters_but_not_bools():
    assert P.check("guidance_scale", 5) is None
    assert P.check("guidance_scale", True) is not None
    assert P.check("device", "cuda:1") is None
    assert P.check("unknown_param", object()) is None  # not ours: left to rclpy


def test_sampler_defaults_come_from_the_checkpoint(tmp_path):
    import json
    import shutil

    bundled = P.checkpoint_defaults("")
    shutil.copytree(bundled_checkpoint(), tmp_path, dirs_exist_ok=True)
    cfg = json.loads((bundled_checkpoint() / "config.json").read_text())
    assert bundled["guidance_scale"] == cfg["sampler"]["guidance_scale"]
    assert bundled["num_inference_steps"] == cfg["sampler"]["num_inference_steps"]
    assert bundled["footprint_sigma"] == cfg["model"]["tactile"]["sigma_eval"] == 3.0
    cfg["sampler"].update(guidance_scale=6.0, num_inference_steps=12, tactile_scale=0.0)
    (tmp_path / "config.json").write_text(json.dumps(cfg))
    assert P.checkpoint_defaults(str(tmp_path)) == {
        "num_inference_steps": 12, "guidance_scale": 6.0, "footprint_sigma": 3.0,
        "tactile_scale": 0.0}
    assert P.checkpoint_defaults(str(tmp_path / "missing")) == {}


def test_an_over_long_task_parameter_is_refused_with_the_cap():
    from dtwm_data import keys

    assert P.check("task", "x" * keys.MAX_TASK_CHARS) is None
    reason = P.check("task", "x" * (keys.MAX_TASK_CHARS + 1))
    assert reason is not None and "task" in reason and str(keys.MAX_TASK_CHARS) in reason
    assert str(keys.MAX_TASK_CHARS + 1) in reason  # the length given, so the user sees by how much


def test_the_paper_sampler_is_one_parameter_away():
    cfg = {**P.defaults(), "num_inference_steps": 1, "guidance_scale": 1.0}
    assert P.predictor_settings(cfg) == {"num_inference_steps": 1, "guidance_scale": 1.0,
                                       "footprint_sigma": cfg["footprint_sigma"],
                                       "tactile_scale": cfg["tactile_scale"], "weights": "teacher",
                                       "world_model": "full"}
    paper = P.predictor_settings({**cfg, "sampler": "paper"})
    assert (paper["num_inference_steps"], paper["guidance_scale"], paper["weights"]) == (30, 6.0, "teacher")
    student = P.predictor_settings({**cfg, "sampler": "student"})
    assert (student["num_inference_steps"], student["weights"]) == (1, "student")
    assert P.check("sampler", "pupil") is not None and P.check("sampler", "paper") is None


def test_checkpoint_defaults_are_read_without_torch():
    """``dtwm --help`` and the parameter listing must not pay for importing torch."""
    import subprocess
    import sys

    code = ("import sys; from dtwm_ros import params as P; d = P.checkpoint_defaults(''); "
            "assert d and 'torch' not in sys.modules, (d, 'torch' in sys.modules)")
    subprocess.run([sys.executable, "-c", code], check=True, timeout=60)
