"""Issue #6 variants end to end: properties not already covered by ``test_tactile.py`` /
``test_dtwm.py`` -- per-variant output shape and zero-initialisation at the model level, the
data-side hooks in both input paths (training == inference, nothing after K), VT-WM's content-free
future tokens, selection by config (train one step, checkpoint, reload as the same variant),
pathway_off = lambda 0, and the full-size parameter facts against the paper (meta device)."""

from __future__ import annotations

import argparse
import copy
import dataclasses

import numpy as np
import pytest
import torch
from pipeline_factory import FakeStore, make_sample, model_batch, tiny_pipeline

from dtwm_data import keys
from dtwm_model.network.config import ModelConfig, TactileConfig
from dtwm_model.network.dtwm import DTWMTransformer
from dtwm_model.network.tactile import TactileInputs, TactilePathway
from dtwm_model.network.variants import build_tactile_pathway, pathway_class, register_pathway, variant_names
from dtwm_model.network.variants.vtwm import VTWMPathway

ALL = sorted(variant_names())
INJECTING = [v for v in ALL if v != "vtwm"]  # variants with a per-block projection
DATA_EDITS = ["touchworld", "taxel_contact", "contact_bit"]  # variants with data-side hooks
# v-prediction (the paper's output): an x0_anchored model's zero output layer would make every
# output zero and cut the gradient to the pathway at initialisation, hiding what is tested here
CFG = dataclasses.replace(ModelConfig.preset("tiny"), prediction="velocity")
T, H, W = 13, 8, 12  # latent grid; 4 x 6 tokens per latent frame
D_FULL = 3072


def _model_cfg(variant: str, base: ModelConfig = CFG) -> ModelConfig:
    return dataclasses.replace(base, tactile=dataclasses.replace(base.tactile, variant=variant))


@pytest.fixture(scope="module")
def backbone():
    torch.manual_seed(0)
    return DTWMTransformer(CFG).double().eval().transformer


def _fresh(variant: str, backbone) -> DTWMTransformer:
    """A freshly initialised pathway of ``variant`` on a shared random backbone."""
    torch.manual_seed(1)
    return DTWMTransformer(_model_cfg(variant), copy.deepcopy(backbone)).double().eval()


def _batch(b=2, seed=0):
    return model_batch(CFG, b, seed, (T, H, W))


# ------------------------------------------------------------------- model-level properties
@pytest.mark.parametrize("variant", ALL)
def test_variant_output_shape_and_zero_initialisation(variant, backbone):
    """Every variant returns (B, z, T, H, W) (VT-WM's appended tokens dropped). At
    initialisation every injecting variant is the backbone exactly (zero projection), and its
    projection still receives gradient, except pathway_off (lambda = 0: nothing flows)."""
    model = _fresh(variant, backbone)
    x, text, tac = _batch()
    out = model(x, 500.0, text, 12, tac)
    assert out.shape == (2, CFG.latent_channels, T, H, W)
    assert torch.isfinite(out).all()
    if variant == "vtwm":
        # the stand-in encoder's output layer is zero: tokens = embedding + observed term
        assert not model.tactile.encoder[3].weight.any() and not model.tactile.encoder[3].bias.any()
        proj = model.tactile.encoder[3].weight
    else:
        with torch.no_grad():
            assert torch.equal(out, model(x, 500.0, text, 12, None))
        proj = model.tactile.injector["0"].proj.weight
    model.train()
    model(x, 500.0, text, 12, tac).square().mean().backward()
    if variant == "pathway_off":
        assert proj.grad is None or not proj.grad.any()
    else:
        assert proj.grad is not None and proj.grad.abs().sum() > 0


def test_vtwm_tokens_after_the_observation_carry_no_reading():
    """Readings after K are the standardised mean (0): the tokens of latent frames after m are
    the same whatever the readings, and differ across samples only by nothing."""
    p = VTWMPathway(TactileConfig(injection_blocks=()), 16).double()
    g = torch.Generator().manual_seed(3)
    with torch.no_grad():
        for q in p.parameters():
            q.copy_(torch.randn(q.shape, generator=g, dtype=q.dtype))
    _, _, tac = _batch(b=2, seed=4)
    m = torch.tensor([3, 3])
    tokens = p.extra_tokens(p.prepare(tac, (4, 6), T, m)).tokens.reshape(2, T, 2, 16)
    assert not torch.allclose(tokens[0, :4], tokens[1, :4])  # observed: the readings matter
    assert torch.allclose(tokens[0, 4:], tokens[1, 4:], atol=1e-12, rtol=0)  # future: they don't
    zero = TactileInputs(tuple(torch.zeros_like(r) for r in tac.readings), tac.centroids, tac.valid)
    ref = p.extra_tokens(p.prepare(zero, (4, 6), T, m)).tokens.reshape(2, T, 2, 16)
    assert torch.allclose(tokens[:, 4:], ref[:, 4:], atol=1e-12, rtol=0)


# ---------------------------------------------------------------------- data-side hooks
@pytest.fixture(scope="module")
def pipe():
    return tiny_pipeline()


def _builder(pipe, variant: str):
    from dtwm_model.network.inputs import InputBuilder

    cfg, _, codec, _, stats = pipe
    pathway = build_tactile_pathway(_model_cfg(variant, cfg.model).tactile, CFG.transformer.inner_dim)
    return InputBuilder(codec, stats, (cfg.height, cfg.width), pathway=pathway)


@pytest.mark.parametrize("variant", DATA_EDITS)
def test_variant_inputs_equal_in_training_and_deployment(variant, pipe):
    """The training path and the ObservedWindow path apply the same data-side edits."""
    from dtwm_data.clip_window import window_from_clip

    builder = _builder(pipe, variant)
    sample = make_sample(3)
    train = builder.training_inputs(builder.encode_clip(sample), keys.OBSERVED_K)
    infer = builder.window_inputs(window_from_clip(sample), keys.OBSERVED_K)
    torch.testing.assert_close(train.skeleton, infer.skeleton, rtol=0, atol=1e-6)
    for h in range(2):
        torch.testing.assert_close(train.tactile.readings[h], infer.tactile.readings[h], rtol=0, atol=0)


@pytest.mark.parametrize("variant", DATA_EDITS)
def test_variant_inputs_see_nothing_after_k(variant, pipe):
    builder = _builder(pipe, variant)
    k = 20
    a, b = make_sample(5), make_sample(5)
    b.pressure[k + 1:] = 0.9
    b.joints[k + 1:, :, :, :2] += 0.002
    ia = builder.training_inputs(builder.encode_clip(a), k)
    ib = builder.training_inputs(builder.encode_clip(b), k)
    assert torch.equal(ia.skeleton, ib.skeleton)
    for h in range(2):
        assert torch.equal(ia.tactile.readings[h], ib.tactile.readings[h])


def test_variant_edits_reach_the_model_inputs(pipe):
    """taxel_contact / contact_bit change the readings, not the skeleton; TouchWorld changes the
    skeleton latents of the observed frames only (panels blank after K), not the readings."""
    base = _builder(pipe, "dtwm")
    sample = make_sample(2)
    ref = base.training_inputs(base.encode_clip(sample), 12)
    stats = pipe[4]
    for variant in ("taxel_contact", "contact_bit"):
        b = _builder(pipe, variant)
        got = b.training_inputs(b.encode_clip(sample), 12)
        assert torch.equal(got.skeleton, ref.skeleton)
        edited = pathway_class(variant).edit_pressure(sample.pressure.astype(np.float32), sample.onhand)
        want = stats.standardize_pressure(edited)
        for h, hand in enumerate(keys.HANDS):
            assert not torch.equal(got.tactile.readings[h], ref.tactile.readings[h])
            assert np.allclose(got.tactile.readings[h][0, :13].numpy(), want[hand][:13], atol=1e-6)
    tw = _builder(pipe, "touchworld")
    assert not tw.composable  # panels are drawn per K, so the skeleton is re-encoded
    got = tw.training_inputs(tw.encode_clip(sample), 12)
    assert not torch.allclose(got.skeleton[:, :, :4], ref.skeleton[:, :, :4])
    torch.testing.assert_close(got.skeleton[:, :, 4:], ref.skeleton[:, :, 4:], rtol=0, atol=1e-5)
    for h in range(2):
        assert torch.equal(got.tactile.readings[h], ref.tactile.readings[h])


# ------------------------------------------------------ selection by config, train, reload
def _variant_pipeline(variant: str, tmp_path):
    """The tiny DTWMConfig with ``variant`` written to JSON and read back the way ``dtwm train
    --config PATH`` does, then the model built from it."""
    from dtwm_model.network.loading import apply_lora, build_model
    from dtwm_model.training.build import TrainOptions, resolve_config

    cfg0, _, codec, text, stats = tiny_pipeline()
    cfg0.model = _model_cfg(variant, cfg0.model)
    path = tmp_path / f"tiny-{variant}.json"
    cfg0.to_json(path)
    args = TrainOptions(clips=tmp_path, out=tmp_path / "run", config=str(path), steps=1, batch_size=1,
                        seed=0, log_every=1, save_every=100)
    cfg = resolve_config(args)
    assert cfg.model.tactile.variant == variant
    torch.manual_seed(0)
    return cfg, apply_lora(build_model(cfg.model)), codec, text, stats


@pytest.mark.parametrize("variant", ["control", "touchworld", "vtwm", "feelworld", "taxel_contact"])
def test_variant_config_trains_and_reloads_as_the_same_variant(variant, tmp_path):
    from dtwm_model import checkpoint as ckpt
    from dtwm_model.inference.predictor import Predictor
    from dtwm_model.network.inputs import InputBuilder
    from dtwm_model.network.loading import trainable_state_dict
    from dtwm_model.training.trainer import Trainer

    cfg, model, codec, text, stats = _variant_pipeline(variant, tmp_path)
    assert type(model.tactile) is pathway_class(variant)
    store = FakeStore([make_sample(0, clip_id="Home/t/ep/000")])
    builder = InputBuilder(codec, stats, (cfg.height, cfg.width), pathway=model.tactile)
    before = {k: v.clone() for k, v in trainable_state_dict(model).items() if k.startswith("tactile.")}
    trainer = Trainer(cfg, model, builder, text, store, store.clip_ids, tmp_path / "run", stats=stats)
    trainer.train(1, progress=False)
    after = trainable_state_dict(trainer.raw_model)
    assert any(not torch.equal(before[k], after[k]) for k in before)  # the pathway trained
    assert ckpt.read_config(tmp_path / "run").model.tactile.variant == variant
    p = Predictor.from_checkpoint(tmp_path / "run", num_inference_steps=1, cache_dir=tmp_path)
    assert type(p.model.tactile) is pathway_class(variant)
    assert p.builder.pathway is p.model.tactile
    for k, v in trainable_state_dict(p.model).items():
        torch.testing.assert_close(v, after[k], rtol=0, atol=0)


def test_pathway_off_by_config_equals_dtwm_at_lambda_zero(tmp_path):
    """The two ways to disable the pathway of a DTWM checkpoint -- variant pathway_off in its
    config, or ``dtwm eval --set tactile_scale=0`` -- predict identical frames; lambda 1 differs."""
    import shutil

    from pipeline_factory import perturb_model

    from dtwm_data.clip_window import window_from_clip
    from dtwm_model import checkpoint as ckpt
    from dtwm_model.inference.predictor import Predictor

    cfg, model, codec, text, stats = tiny_pipeline()
    perturb_model(model)
    ckpt.save_checkpoint(tmp_path / "dtwm", model, cfg, stats=stats, codec=codec, text=text)
    shutil.copytree(tmp_path / "dtwm", tmp_path / "off")
    off_cfg = ckpt.read_config(tmp_path / "off")
    off_cfg.model = _model_cfg("pathway_off", off_cfg.model)
    off_cfg.to_json(tmp_path / "off" / ckpt.CONFIG_FILE)
    window = window_from_clip(make_sample(1))
    kw = dict(num_inference_steps=2, cache_dir=tmp_path)
    on = Predictor.from_checkpoint(tmp_path / "dtwm", **kw).predict(window).frames
    scale0 = Predictor.from_checkpoint(tmp_path / "dtwm", tactile_scale=0.0, **kw).predict(window).frames
    by_cfg = Predictor.from_checkpoint(tmp_path / "off", **kw)
    assert float(by_cfg.model.tactile.scale) == 0.0
    assert np.array_equal(by_cfg.predict(window).frames, scale0)
    assert not np.array_equal(on, scale0)


# ------------------------------------------------------------ full-size parameter facts
def _full_counts() -> dict[str, dict[str, int]]:
    out = {}
    for name in ALL:
        with torch.device("meta"):
            p = build_tactile_pathway(TactileConfig(variant=name), D_FULL)
        groups = {k: sum(x.numel() for x in v) for k, v in p.parameter_groups().items()}
        groups["total"] = sum(x.numel() for x in p.parameters())
        out[name] = groups
    return out


def test_full_size_differences_between_variants_and_the_shared_offset():
    """Paper (table "Each existing visual-tactile world model ..."): TouchWorld 51,581,725,
    VT-WM 23,236,381, FeelWorld 51,597,090; DTWM / control / the inputs = TouchWorld. Every
    variant, VT-WM included, sits the same amount below the paper: the paper's tactile
    embedding (4,349,725) minus ours. So every difference between variants is the paper's."""
    from dtwm_model.network.loading import PAPER_COUNTS, PAPER_TACTILE

    c = _full_counts()
    paper = {**PAPER_TACTILE, "control": PAPER_TACTILE["dtwm"], "taxel_contact": PAPER_TACTILE["dtwm"],
             "contact_bit": PAPER_TACTILE["dtwm"], "pathway_off": PAPER_TACTILE["dtwm"]}
    shared = PAPER_COUNTS["tactile_embedding"] - c["dtwm"]["tactile_embedding"]
    assert shared == 3_311_389
    for name in INJECTING:
        assert paper[name] - c[name]["total"] == shared, name
        assert c[name]["injector"] + c[name]["tactile_embedding"] == c[name]["total"]
    assert c["feelworld"]["total"] - c["touchworld"]["total"] == 5 * (D_FULL + 1) == 15_365
    # VT-WM: the paper's figure is exactly its embedding plus the LN-linear-SiLU-linear encoder
    encoder = 2 * D_FULL + 2 * (D_FULL * D_FULL + D_FULL)
    assert PAPER_TACTILE["vtwm"] - PAPER_COUNTS["tactile_embedding"] == encoder
    with torch.device("meta"):
        vt = build_tactile_pathway(TactileConfig(variant="vtwm"), D_FULL)
    assert sum(x.numel() for x in vt.encoder.parameters()) == encoder
    assert c["vtwm"]["total"] == c["vtwm"]["tactile_embedding"] + encoder
    assert paper["vtwm"] - c["vtwm"]["total"] == shared
    for a in paper:
        for b in paper:
            assert paper[a] - paper[b] == c[a]["total"] - c[b]["total"], (a, b)


def test_model_info_reports_the_same_counts_for_tiny_and_full_tactile():
    from dtwm_model.network.loading import tactile_by_variant

    full = _full_counts()
    assert tactile_by_variant(ModelConfig.preset("full")) == {k: v["total"] for k, v in full.items()}
    tiny = tactile_by_variant(CFG)
    assert len({tiny[v] for v in ("dtwm", "control", "touchworld", "taxel_contact", "contact_bit",
                                  "pathway_off")}) == 1  # capacity-matched at tiny size too
    d = CFG.transformer.inner_dim
    assert tiny["feelworld"] - tiny["dtwm"] == len(CFG.tactile.injection_blocks) * (d + 1)


def test_data_hooks_are_static_and_identity_for_dtwm():
    """The input builder calls the hooks on the class; DTWM / control / VT-WM / FeelWorld leave
    the data untouched."""
    p = np.random.default_rng(0).random((5, 2, 21, 21)).astype(np.float32)
    video = np.zeros((5, 96, 128, 3), np.uint8)
    onhand = np.ones((2, 21, 21), bool)
    for name in ("dtwm", "control", "vtwm", "feelworld", "pathway_off"):
        cls = pathway_class(name)
        assert cls.edit_pressure is TactilePathway.edit_pressure
        assert cls.edit_skeleton_video is TactilePathway.edit_skeleton_video
        assert cls.edit_pressure(p, onhand) is p and cls.edit_skeleton_video(video, p, 4) is video


def test_train_cli_variant_flag_selects_the_pathway():

    from dtwm_model.commands.train import configure_parser
    from dtwm_model.training.build import TrainOptions, resolve_config

    parser = argparse.ArgumentParser()
    configure_parser(parser)
    args = parser.parse_args(["--config", "tiny", "--clips", "x", "--out", "y", "--variant", "feelworld"])
    assert resolve_config(TrainOptions.from_namespace(args)).model.tactile.variant == "feelworld"
    args = parser.parse_args(["--config", "tiny", "--clips", "x", "--out", "y"])
    assert resolve_config(TrainOptions.from_namespace(args)).model.tactile.variant == "dtwm"
    with pytest.raises(ValueError, match="variant"):
        resolve_config(TrainOptions.from_namespace(parser.parse_args(
            ["--config", "tiny", "--clips", "x", "--out", "y", "--variant", "nonsense"])))


# ------------------------------------------------------------------- a plug-in variant
@pytest.fixture
def doubled_variant():
    """A variant defined here, outside the package: DTWM with its residual doubled."""
    from dtwm_model.network.variants import registry
    from dtwm_model.network.variants.dtwm import FootprintPathway

    @register_pathway("test_doubled")
    class Doubled(FootprintPathway):
        def residual(self, block_index, state, first, count):
            return 2.0 * super().residual(block_index, state, first, count)

    yield Doubled
    registry._PATHWAYS.pop("test_doubled")


def test_a_registered_variant_validates_trains_saves_and_predicts(doubled_variant, tmp_path):
    """register_pathway end to end: the config accepts the new name, the model builds it, one
    training step moves its parameters, and the saved checkpoint predicts with it."""
    from dtwm_data.clip_window import window_from_clip
    from dtwm_model.inference.predictor import Predictor
    from dtwm_model.network.inputs import InputBuilder
    from dtwm_model.training.trainer import Trainer

    assert "test_doubled" in variant_names() and doubled_variant.name == "test_doubled"
    cfg, model, codec, text, stats = _variant_pipeline("test_doubled", tmp_path)
    assert type(model.tactile) is doubled_variant
    store = FakeStore([make_sample(0, clip_id="Home/t/ep/000")])
    builder = InputBuilder(codec, stats, (cfg.height, cfg.width), pathway=model.tactile)
    before = [p.detach().clone() for p in model.tactile.parameters()]
    Trainer(cfg, model, builder, text, store, store.clip_ids, tmp_path / "run",
            stats=stats).train(1, progress=False)
    assert any(not torch.equal(a, b.detach()) for a, b in zip(before, model.tactile.parameters()))
    p = Predictor.from_checkpoint(tmp_path / "run", num_inference_steps=1, cache_dir=tmp_path)
    assert type(p.model.tactile) is doubled_variant
    frames = p.predict(window_from_clip(make_sample(1))).frames
    assert frames.shape[0] == keys.PREDICT_FRAMES and frames.dtype == np.uint8


def test_register_pathway_refuses_a_taken_name():
    from dtwm_model.network.variants.dtwm import FootprintPathway

    class Other(FootprintPathway):
        pass

    with pytest.raises(ValueError, match="already"):
        register_pathway("dtwm")(Other)
    assert pathway_class("dtwm") is FootprintPathway
    with pytest.raises(KeyError, match="not registered"):
        pathway_class("nonsense")
