"""Input builder: inpaint layout, training == inference inputs, nothing after K leaks in."""

from __future__ import annotations

import numpy as np
import pytest
import torch
from pipeline_factory import make_sample, tiny_pipeline

from dtwm_data import keys
from dtwm_data.clip_window import window_from_clip
from dtwm_model.network.inputs import InputBuilder, frames_to_tensor, inpaint_mask, resize_video, to_uint8


@pytest.fixture(scope="module")
def pipe():
    cfg, model, codec, text, stats = tiny_pipeline()
    return cfg, InputBuilder(codec, stats, (cfg.height, cfg.width), pathway=model.tactile)


def test_frames_to_tensor_range_and_resize():
    frames = np.zeros((5, 40, 60, 3), np.uint8)
    frames[:, :, :, 0] = 255
    x = frames_to_tensor(frames, (16, 24))
    assert x.shape == (3, 5, 16, 24)
    assert x[0].min() == 1.0 and x[1].max() == -1.0


def test_resize_video_is_torch_bilinear_and_to_uint8_rounds():
    g = torch.Generator().manual_seed(0)
    video = torch.rand(3, 5, 12, 16, generator=g) * 2 - 1
    for hw in [(18, 24), (30, 37), (6, 8), (7, 11)]:  # enlarging and shrinking: torch's bilinear
        want = torch.nn.functional.interpolate(video.permute(1, 0, 2, 3), size=hw, mode="bilinear",
                                               align_corners=False).permute(1, 0, 2, 3)
        got = resize_video(video, hw)
        assert got.shape == (3, 5, *hw) and (got - want).abs().max() < 1e-4
    assert resize_video(video, (12, 16)) is video
    levels = to_uint8(torch.tensor([-1.0, -0.999, 0.0, 0.5, 1.0, 3.0]).reshape(1, 1, 1, 6).expand(3, 1, 1, 6))
    assert levels.shape == (1, 1, 6, 3) and levels[0, 0, :, 0].tolist() == [0, 0, 128, 191, 255, 255]


def test_inpaint_mask_layout():
    m = inpaint_mask(12, 49, (2, 3))
    assert m.shape == (4, 13, 2, 3)
    assert (m[:, :4] == 1).all() and (m[:, 4:] == 0).all()
    # K = 5: latent 2 covers pixel frames 5..8; only frame 5 (its first slot) is known
    m5 = inpaint_mask(5, 49, (1, 1))[:, :, 0, 0]
    assert m5[:, 2].tolist() == [1.0, 0.0, 0.0, 0.0]
    assert (m5[:, :2] == 1).all() and (m5[:, 3:] == 0).all()


def test_training_inputs_equal_window_inputs(pipe):
    """The training path (composed from the cached full-clip encoding) and the deployment path
    (encoding the observed window) give identical tensors at K = 12."""
    cfg, builder = pipe
    sample = make_sample(3)
    train = builder.training_inputs(builder.encode_clip(sample), keys.OBSERVED_K)
    infer = builder.window_inputs(window_from_clip(sample), keys.OBSERVED_K)
    for name in ("mask", "reference", "skeleton"):
        torch.testing.assert_close(getattr(train, name), getattr(infer, name), rtol=0, atol=0)
    for h in range(2):
        torch.testing.assert_close(train.tactile.readings[h], infer.tactile.readings[h], rtol=0, atol=0)
    torch.testing.assert_close(train.tactile.centroids, infer.tactile.centroids, rtol=0, atol=0)
    assert torch.equal(train.tactile.valid, infer.tactile.valid)
    assert train.prompts == infer.prompts == [keys.instruction_for_task("pour_water")]


def test_anchored_reference_holds_frame_k_in_training_and_deployment(pipe):
    """Anchored inputs: every predicted latent frame of the reference encodes frame K held,
    identically whether composed from the cache (training) or encoded from the window."""
    cfg, plain = pipe
    builder = InputBuilder(plain.codec, plain.stats, plain.hw, pathway=plain.pathway, anchored=True)
    sample = make_sample(3)
    for k in (8, 12, 16):
        train = builder.training_inputs(builder.encode_clip(sample), k)
        infer = builder.window_inputs(window_from_clip(sample, k), k)
        torch.testing.assert_close(train.reference, infer.reference, rtol=0, atol=1e-6)
        held = sample.video.copy()
        held[k + 1:] = held[k]
        expected = builder.codec.encode(frames_to_tensor(held, builder.hw)[None])
        torch.testing.assert_close(infer.reference, expected, rtol=0, atol=1e-6)
        m = k // 4
        torch.testing.assert_close(train.reference[:, :, : m + 1],
                                   plain.training_inputs(plain.encode_clip(sample), k).reference[:, :, : m + 1])


def test_composed_equals_direct_encoding(pipe):
    cfg, builder = pipe
    sample = make_sample(4)
    direct = InputBuilder(builder.codec, builder.stats, builder.hw, pathway=None)
    direct.composable = False  # force per-K re-encoding
    for k in (4, 20, 44):
        a = builder.training_inputs(builder.encode_clip(sample), k)
        b = direct.training_inputs(direct.encode_clip(sample), k)
        torch.testing.assert_close(a.reference, b.reference, rtol=1e-5, atol=1e-5)
        torch.testing.assert_close(a.skeleton, b.skeleton, rtol=1e-5, atol=1e-5)


def test_nothing_after_k_reaches_the_inputs(pipe):
    cfg, builder = pipe
    k, m = 20, 5
    a, b = make_sample(5), make_sample(5)
    b.video[k + 1:] = 255 - b.video[k + 1:]
    b.joints[k + 1:, :, :, :2] += 0.002
    b.pressure[k + 1:] = 0.9
    ia = builder.training_inputs(builder.encode_clip(a), k)
    ib = builder.training_inputs(builder.encode_clip(b), k)
    for name in ("reference", "skeleton", "mask"):
        torch.testing.assert_close(getattr(ia, name), getattr(ib, name), rtol=0, atol=0)
    for h in range(2):
        assert torch.equal(ia.tactile.readings[h], ib.tactile.readings[h])
        assert (ia.tactile.readings[h][0, k + 1:] == 0).all()
    assert not ia.tactile.valid[0, m + 1:].any() and ia.tactile.valid[0, : m + 1].all()
    # the targets and the loss-weight hand locations do see the future
    assert not torch.equal(ia.latents, ib.latents)
    assert ia.loss_valid[0].all()
    assert not torch.equal(ia.loss_centroids, ib.loss_centroids)


def test_model_input_channel_order(pipe):
    cfg, builder = pipe
    inp = builder.training_inputs(builder.encode_clip(make_sample(6)), 8)
    z = cfg.model.latent_channels
    noisy = torch.randn_like(inp.latents)
    x = inp.model_input(noisy)
    assert x.shape[1] == cfg.model.in_channels == 3 * z + 4
    torch.testing.assert_close(x[:, :z, :3], inp.reference[:, :, :3])  # observed latents clean
    torch.testing.assert_close(x[:, :z, 3:], noisy[:, :, 3:])
    torch.testing.assert_close(x[:, z:z + 4], inp.mask)
    torch.testing.assert_close(x[:, z + 4:2 * z + 4], inp.reference)
    torch.testing.assert_close(x[:, 2 * z + 4:], inp.skeleton)


def test_bad_k_and_window_length_are_rejected(pipe):
    cfg, builder = pipe
    enc = builder.encode_clip(make_sample(7))
    with pytest.raises(ValueError, match="multiple of 4"):
        builder.training_inputs(enc, 10)
    with pytest.raises(ValueError, match="K \\+ 1"):
        builder.window_inputs(window_from_clip(make_sample(7), 8), 12)


def test_clip_encoder_cache_persists(pipe, tmp_path):
    from dtwm_model.network.inputs import ClipEncoder

    cfg, builder = pipe
    sample = make_sample(8, clip_id="Home/t/ep/008")
    first = ClipEncoder(builder, tmp_path).get(sample.clip_id, lambda: sample)
    assert (tmp_path / "Home__t__ep__008.safetensors").is_file()

    def fail():
        raise AssertionError("the cached clip was decoded again")

    again = ClipEncoder(builder, tmp_path).get(sample.clip_id, fail)
    torch.testing.assert_close(again.latents, first.latents, rtol=0, atol=0)
    torch.testing.assert_close(again.skeleton, first.skeleton, rtol=0, atol=0)
    assert again.prompt == first.prompt
    for name, value in first.__dict__.items():  # every field, numpy arrays as numpy
        got = again.__dict__[name]
        if isinstance(value, np.ndarray):
            assert isinstance(got, np.ndarray)
            np.testing.assert_array_equal(got, value)
        elif isinstance(value, torch.Tensor):
            torch.testing.assert_close(got, value, rtol=0, atol=0)
        elif isinstance(value, tuple):
            for g, v in zip(got, value):
                torch.testing.assert_close(g, v, rtol=0, atol=0)
        else:
            assert got == value, name


def test_clip_encoder_cache_never_unpickles(pipe, tmp_path, caplog):
    """A cache file that is not a clip encoding (here a pickle) is never unpickled: it is
    named in a warning, encoded again and overwritten."""
    from dtwm_model.network.inputs import ClipEncoder, load_encoding

    cfg, builder = pipe
    sample = make_sample(8, clip_id="Home/t/ep/009")
    bad = tmp_path / "Home__t__ep__009.safetensors"
    torch.save({"latents": torch.zeros(1)}, bad)  # a pickle under the cache's name
    enc = ClipEncoder(builder, tmp_path)
    got = enc.get(sample.clip_id, lambda: sample)
    assert enc.misses == 1 and "Home__t__ep__009.safetensors: unreadable clip encoding" in caplog.text
    torch.testing.assert_close(load_encoding(bad).latents, got.latents, rtol=0, atol=0)
