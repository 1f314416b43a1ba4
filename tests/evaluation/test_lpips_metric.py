"""The LPIPS pipeline against the ``lpips`` package called directly.

Every test here runs with a randomly initialised AlexNet trunk (the ImageNet weights cannot be
downloaded); the values are therefore not LPIPS figures, only a check that our conversion,
batching and feature reuse reproduce the package's own forward pass with the same weights.
"""

from __future__ import annotations

import warnings

import lpips
import numpy as np
import pytest
import torch
import torchvision

from dtwm_eval import lpips_metric
from dtwm_eval.lpips_metric import ALEXNET_FILE, LPIPSMetric, LPIPSWeightsMissing


def _direct(model: lpips.LPIPS, pred: np.ndarray, gt: np.ndarray) -> np.ndarray:
    """The package's forward on [-1, 1] tensors, one frame pair at a time."""
    out = []
    for p, g in zip(pred, gt):
        tp = torch.from_numpy(p).permute(2, 0, 1)[None].float() / 127.5 - 1
        tg = torch.from_numpy(g).permute(2, 0, 1)[None].float() / 127.5 - 1
        with torch.no_grad():
            out.append(float(model(tp, tg)))
    return np.array(out)


def _package_model_with(state: dict) -> lpips.LPIPS:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)  # torchvision's 'pretrained' deprecation
        model = lpips.LPIPS(pretrained=True, net="alex", pnet_rand=True, verbose=False).eval()
    model.load_state_dict(state)
    return model


def test_pipeline_matches_the_lpips_package(random_lpips, small_pair):
    gt, pred = small_pair
    p, g = pred[13:30], gt.frames[13:30]  # 17 frames: more than one batch of 12
    ours = random_lpips(p, g)
    ref = _direct(_package_model_with(random_lpips.model.state_dict()), p, g)
    np.testing.assert_allclose(ours, ref, rtol=1e-5, atol=1e-6)
    assert np.all(ours > 0)
    np.testing.assert_allclose(random_lpips(g[:3], g[:3]), 0.0, atol=1e-7)


def test_shared_reference_features_give_the_same_distances(random_lpips, small_pair):
    gt, pred = small_pair
    p, g = pred[13:20], gt.frames[13:20]
    both = random_lpips.distances(g, {"a": p, "b": p[::-1].copy()})
    np.testing.assert_allclose(both["a"], random_lpips(p, g), rtol=1e-6)
    np.testing.assert_allclose(both["b"], random_lpips(p[::-1].copy(), g), rtol=1e-6)


def test_random_trunk_is_named_and_seeded(random_lpips):
    assert random_lpips.name == "lpips_random_backbone"
    other = LPIPSMetric(random_backbone=True, seed=0)
    a, b = random_lpips.model.state_dict(), other.model.state_dict()
    assert all(torch.equal(a[k], b[k]) for k in a)
    # the calibrated head is the package's file, not random
    head = torch.load(lpips_metric.lpips_head_path(), map_location="cpu")
    assert torch.equal(a["lin0.model.1.weight"], head["lin0.model.1.weight"])


def test_missing_weights_name_the_file_and_where_to_put_it(tmp_path, monkeypatch):
    monkeypatch.setenv("TORCH_HOME", str(tmp_path / "torch"))
    with pytest.raises(LPIPSWeightsMissing) as err:
        LPIPSMetric()
    msg = str(err.value)
    assert ALEXNET_FILE in msg and str(tmp_path / "torch" / "hub" / "checkpoints") in msg
    with pytest.raises(LPIPSWeightsMissing, match="--alexnet-weights"):
        LPIPSMetric(tmp_path / "nowhere.pth")


def test_no_download_is_ever_attempted(monkeypatch):
    def refuse(*a, **k):
        raise AssertionError("a download was attempted")

    monkeypatch.setattr(torch.hub, "load_state_dict_from_url", refuse)
    monkeypatch.setattr(torch.hub, "download_url_to_file", refuse)
    LPIPSMetric(random_backbone=True)


def test_real_trunk_loads_from_a_torchvision_checkpoint(tmp_path):
    """A torchvision-format AlexNet file (random values standing in for the ImageNet ones)
    lands in the lpips trunk; the hash check refuses it as not the real file."""
    torch.manual_seed(1)
    full = torchvision.models.alexnet(weights=None).state_dict()
    state = {k: v for k, v in full.items() if k.startswith("features.")}  # the classifier is unused
    path = tmp_path / ALEXNET_FILE
    torch.save(state, path)
    with pytest.raises(ValueError, match="sha256"):
        LPIPSMetric(path)
    metric = LPIPSMetric(tmp_path, verify_hash=False)  # a folder holding the file also works
    assert metric.name == "lpips" and metric.weights_path == path
    assert torch.equal(metric.model.net.slice1._modules["0"].weight, state["features.0.weight"])
    assert torch.equal(metric.model.net.slice5._modules["10"].bias, state["features.10.bias"])


def _real_weights_present() -> bool:
    try:
        lpips_metric.find_alexnet_weights()
    except LPIPSWeightsMissing:
        return False
    return True


@pytest.mark.skipif(not _real_weights_present(), reason="AlexNet ImageNet weights not in torchvision's cache")
def test_real_lpips_penalises_blur(small_pair):
    """Only with the real weights: the paper's direction, LPIPS rising as the prediction blurs."""
    from dtwm_eval.metrics import gaussian_blur_frames

    gt, pred = small_pair
    metric = LPIPSMetric()
    p, g = pred[13:25], gt.frames[13:25]
    values = [metric(p, g).mean()] + [metric(gaussian_blur_frames(p, s), g).mean() for s in (1, 2, 3)]
    assert metric.name == "lpips" and np.all(np.diff(values) > 0), values
