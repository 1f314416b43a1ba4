"""benchmarks/gpu_check.py at reduced size on CPU (so the one-shot GPU script cannot rot), and
the analytic FLOP model of benchmarks/flops.py against torch's FlopCounterMode."""

from __future__ import annotations

import json
import time

import pytest
import torch
from torch.nn.attention import SDPBackend, sdpa_kernel
from torch.utils.flop_counter import FlopCounterMode

from benchmarks import flops
from benchmarks import gpu_check as gc
from dtwm_data import keys

SMALL = ["--device", "cpu", "--layers", "1", "--heads", "2", "--head-dim", "16", "--ffn-dim", "64",
         "--text-dim", "32", "--text-len", "8", "--vae-dim", "4", "--repeats", "1",
         "--compile-backend", "eager"]


def _count(fn) -> float:
    counter = FlopCounterMode(display=False)
    # the math kernel decomposes into matmuls the counter sees (CPU's fused kernel it does not)
    with counter, sdpa_kernel([SDPBackend.MATH]), torch.no_grad():
        fn()
    return float(counter.get_total_flops())


def test_flop_model_equals_the_counted_flops_in_every_mode(tmp_path):
    args = gc.parse_args(SMALL + ["--layers", "2", "--frame-hw", "64x96", "--out", str(tmp_path)])
    cfg = gc.reduced_config(args)
    bench = gc.Bench(args, cfg, torch.device("cpu"), torch.float32, gc.Clock(60))
    gc.section_build(bench)
    model, inp, text = bench.model, bench.inputs, bench.text
    x = inp.model_input(torch.randn_like(inp.reference))
    t = torch.tensor([500.0])
    k = keys.OBSERVED_K
    full = _count(lambda: model(x, t, text[:1], k, tactile=inp.tactile))
    with torch.no_grad():
        cache = model.encode_observed(x, text[:1], k, inp.tactile)
    record = _count(lambda: model.encode_observed(x, text[:1], k, inp.tactile))
    cached = _count(lambda: model(x, t, text[:1], k, tactile=inp.tactile, observed_cache=cache))
    for mode, counted in (("full", full), ("record", record), ("cached", cached)):
        assert flops.forward_flops(cfg, k, mode)["total"] == pytest.approx(counted, rel=1e-9), mode
    assert full > cached > record > 0
    # block-causal: fewer score pairs than a dense T x T attention, more than the diagonal
    s, pairs = flops.layout_of(cfg, k).queries_and_pairs("full")
    assert s == keys.LATENT_FRAMES * 2 * 3 and s * s > pairs > s * 2 * 3 * 4


def test_full_size_deployment_layout_and_floor():
    args = gc.parse_args(["--out", "unused"])
    cfg = gc.reduced_config(args)
    lay = flops.layout_of(cfg, keys.OBSERVED_K)
    assert cfg.token_hw == (12, 16) and lay.tokens_per_frame * keys.LATENT_FRAMES == 2496
    assert lay.chunk_frames() == [4, 4, 4, 1]
    total = flops.forward_flops(cfg, keys.OBSERVED_K)["total"]
    assert 24.0e12 < total < 24.5e12  # docs/GPU.md's derivation: 24.24 TFLOP
    assert flops.floor_ms(total, 989.0) == pytest.approx(total / 989e12 * 1e3)


@pytest.fixture(scope="module")
def smoke(tmp_path_factory):
    out = tmp_path_factory.mktemp("gpu_check")
    # 4 steps and one window-to-frames setting keep the smoke run to seconds of CPU
    rc = gc.main(SMALL + ["--frame-hw", "32x32", "--steps", "4", "--e2e", "paper_30_steps_cfg",
                          "--out", str(out)])
    return rc, json.loads((out / "gpu_check.json").read_text()), (out / "gpu_check.md").read_text()


def test_smoke_run_answers_every_section(smoke):
    rc, doc, md = smoke
    sections = doc["sections"]
    assert rc == 0 and list(sections) == list(gc.SECTIONS)
    assert all(e["status"] == "ok" for e in sections.values()), {n: e.get("error") for n, e in sections.items()}
    fwd = sections["forward"]["result"]
    assert fwd["seconds"] > 0 and fwd["floor_ms"] > 0 and fwd["measured_over_floor"] > 1
    sdpa = sections["sdpa"]["result"]
    # the restriction reaches the model's attention: CPU has no memory-efficient kernel
    assert sdpa["MATH"]["available"] and not sdpa["EFFICIENT_ATTENTION"]["available"]
    sampler = sections["sampler"]["result"]
    assert sampler["naive"]["model_calls"] == 8 and sampler["cached_batched"]["model_calls"] == 4
    assert all(sampler[v]["max_abs_diff_vs_naive"] < 1e-3 for v in gc.SAMPLER_VARIANTS)
    few = sections["few_step"]["result"]
    assert few["model"].startswith("random model") and few["steps_2"]["model_calls"] == 2
    e2e = sections["e2e"]["result"]["paper_30_steps_cfg"]
    assert e2e["stages"]["model_calls"] == 4 and list(sections["e2e"]["result"]) == ["paper_30_steps_cfg"]
    assert e2e["frames"] == [keys.PREDICT_FRAMES, 32, 32, 3] and e2e["stages"]["decode"] > 0
    comp = sections["compile"]["result"]
    assert comp["compiled_forward"]["compile_seconds"] >= 0 and "compiled_prediction" in comp
    assert "REDUCED size" in md and md.count("| sampler |") == 4


def test_a_failing_section_is_recorded_and_the_rest_run(tmp_path, monkeypatch):
    def broken(bench):
        raise RuntimeError("compile unavailable here")

    monkeypatch.setitem(gc.RUNNERS, "forward", broken)
    rc = gc.main(SMALL + ["--frame-hw", "32x32", "--out", str(tmp_path), "--sections", "forward", "few_step",
                          "--few-steps", "1"])
    doc = json.loads((tmp_path / "gpu_check.json").read_text())
    assert rc == 1 and doc["sections"]["forward"]["status"] == "error"
    assert "compile unavailable here" in doc["sections"]["forward"]["error"]
    assert doc["sections"]["few_step"]["status"] == "ok"


def test_a_spent_budget_skips_instead_of_overrunning(tmp_path, monkeypatch):
    build = gc.section_build

    def slow_build(bench):  # the build outlasts the budget however fast this machine is
        out = build(bench)
        time.sleep(0.05)
        return out

    monkeypatch.setattr(gc, "section_build", slow_build)
    rc = gc.main(SMALL + ["--frame-hw", "32x32", "--out", str(tmp_path), "--budget", "0.01",
                          "--sections", "sampler"])
    doc = json.loads((tmp_path / "gpu_check.json").read_text())
    assert doc["sections"]["sampler"]["status"] == "skipped" and rc == 0


def test_an_interrupted_section_keeps_its_partial_rows(tmp_path, monkeypatch):
    def cut_short(bench):
        bench.partial({"compiled_forward": {"seconds": 0.5, "repeats": 1}})
        raise KeyboardInterrupt  # what the .sh's hard stop (SIGINT) raises

    monkeypatch.setitem(gc.RUNNERS, "compile", cut_short)
    rc = gc.main(SMALL + ["--frame-hw", "32x32", "--out", str(tmp_path), "--sections", "compile"])
    doc = json.loads((tmp_path / "gpu_check.json").read_text())
    assert rc == 130 and doc["sections"]["compile"]["status"] == "interrupted"
    assert doc["sections"]["compile"]["partial"]["compiled_forward"]["seconds"] == 0.5
    assert "| compile | compiled_forward | 0.5000 |" in (tmp_path / "gpu_check.md").read_text()
