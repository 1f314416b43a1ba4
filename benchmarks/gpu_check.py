"""Full-size DTWM on one GPU, in one run: speed, memory and the FLOP floor, with random weights.

    python benchmarks/gpu_check.py --out gpu_check/               # full size, CUDA, bf16
    python benchmarks/gpu_check.py --device cpu --layers 1 --heads 2 --head-dim 16 --ffn-dim 64 \\
        --text-dim 32 --text-len 8 --vae-dim 4 --frame-hw 64x64 --out smoke/   # the suite's smoke run

Nothing is downloaded: the DTWM transformer (Wan2.2-TI2V-5B shape, 148 input channels) and the
Wan2.2 VAE are built from their configs with random weights in the target dtype; the prompt
embeddings are random tensors of umt5-xxl's shape (the node serves them from its prompt cache,
so the text encoder is not on the per-window path). Conditioning is the deployment layout:
K = 12, 4 observed + 9 predicted latent frames, 13 x 12 x 16 = 2496 tokens at 384 x 512.

Sections (each guarded: an error or a spent budget is recorded and the next one runs):

* ``build``     -- building the model on the device; parameter count.
* ``forward``   -- one full forward (B = 1, 2496 tokens): seconds, the analytic matmul FLOPs
                   (``benchmarks/flops.py``, ``docs/GPU.md``) beside those counted by
                   ``torch.utils.flop_counter.FlopCounterMode``, the floor at ``--peak-tflops``
                   and measured / floor.
* ``sdpa``      -- the same forward under each ``torch.nn.attention.sdpa_kernel`` backend
                   (flash, efficient, cudnn, math): which ran, which are unavailable and why.
* ``sampler``   -- a ``--steps`` step CFG ``--guidance`` prediction: naive (no cache, branches
                   unbatched), cached only, batched only, cached + batched; the largest
                   difference to naive.
* ``few_step``  -- the few-step student path at ``--few-steps`` steps, guidance folded into the
                   student (one branch, one forward per step). With ``dtwm_model.training.distill``'s
                   ``benchmark_student(cfg, teacher)`` hook present, its student is timed;
                   otherwise the random model (same architecture, so the same time), labelled so.
* ``e2e``       -- window to 36 frames through ``Predictor.predict`` (VAE encode of the observed
                   frames and skeleton video, sampling, VAE decode), stage by stage.
* ``compile``   -- ``torch.compile`` of every block of the loop: compile seconds (first call
                   minus a steady call) apart from steady seconds, forward and cached prediction.

Every timing: warm-up call(s) first, ``torch.cuda.synchronize`` around each timed call, the
median of up to ``--repeats`` calls that fit the section's share of ``--budget``. Peak memory
(``torch.cuda.max_memory_allocated``) per section and overall. ``--out`` gets
``gpu_check.json`` and ``gpu_check.md``, rewritten after every section, so a run cut short
keeps what it measured.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import statistics
import sys
import time
import traceback
from pathlib import Path

import torch

from dtwm_data import keys
from dtwm_model.network.pipeline_config import PAPER_SAMPLER

if __package__ in (None, ""):  # run as a script: the repository root holds the benchmarks package
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from benchmarks import flops  # noqa: E402
from benchmarks.gpu_report import write_markdown  # noqa: E402

SECTIONS = ("build", "forward", "sdpa", "sampler", "few_step", "e2e", "compile")
# share of --budget per section (build takes what it takes; it is needed by everything)
SHARES = {"forward": 0.08, "sdpa": 0.10, "sampler": 0.25, "few_step": 0.10, "e2e": 0.20, "compile": 0.27}
H100_BF16_DENSE_TFLOPS = 989.0
SDPA_BACKENDS = ("FLASH_ATTENTION", "EFFICIENT_ATTENTION", "CUDNN_ATTENTION", "MATH")


def parse_args(argv=None):
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--out", type=Path, required=True, help="folder for gpu_check.json / gpu_check.md")
    p.add_argument("--config", default="full", help="full | tiny | DTWMConfig JSON (default full)")
    p.add_argument("--device", default="cuda")
    p.add_argument("--dtype", default=None, help="bfloat16 | float32 (default: bf16 on CUDA, fp32 on CPU)")
    g = p.add_argument_group("reduced size (smoke runs; default: the config's)")
    g.add_argument("--layers", type=int, default=None, help="transformer blocks")
    g.add_argument("--heads", type=int, default=None, help="attention heads")
    g.add_argument("--head-dim", type=int, default=None, help="channels per head")
    g.add_argument("--ffn-dim", type=int, default=None, help="feed-forward width")
    g.add_argument("--text-dim", type=int, default=None, help="prompt embedding width")
    g.add_argument("--text-len", type=int, default=None, help="prompt tokens")
    g.add_argument("--vae-dim", type=int, default=None, help="Wan VAE encoder and decoder base width")
    g.add_argument("--frame-hw", default=None, help="frame size HxW (multiples of 32)")
    p.add_argument("--steps", type=int, default=30, help="steps of the reference prediction (paper: 30)")
    p.add_argument("--guidance", type=float, default=PAPER_SAMPLER["guidance_scale"], help="CFG scale (paper: 6.0)")
    p.add_argument("--few-steps", type=int, nargs="+", default=[1, 2, 4], help="few-step path steps")
    p.add_argument("--e2e", nargs="+", default=None, metavar="SETTING",
                   help="window-to-frames settings to run (default all: paper_30_steps_cfg, few_step_1, few_step_4)")
    p.add_argument("--repeats", type=int, default=3, help="timed calls per measurement, at most")
    p.add_argument("--budget", type=float, default=540.0, help="seconds for the whole run")
    p.add_argument("--sections", nargs="+", default=list(SECTIONS), choices=SECTIONS)
    p.add_argument("--compile-backend", default="inductor", help="torch.compile backend (eager: smoke)")
    p.add_argument("--peak-tflops", type=float, default=H100_BF16_DENSE_TFLOPS,
                   help="dense peak of the device for the floor (H100 SXM bf16: 989)")
    p.add_argument("--seed", type=int, default=0)
    return p.parse_args(argv)


# ------------------------------------------------------------------------------ config
def reduced_config(args):
    """The ``DTWMConfig`` of ``--config`` with the reduced-size overrides applied (validated)."""
    from dtwm_model.network.pipeline_config import DTWMConfig

    cfg = DTWMConfig.preset(args.config)
    tr = cfg.model.transformer
    tr = dataclasses.replace(tr, **{k: v for k, v in {
        "num_layers": args.layers, "num_attention_heads": args.heads, "attention_head_dim": args.head_dim,
        "ffn_dim": args.ffn_dim, "text_dim": args.text_dim}.items() if v is not None})
    blocks = tuple(b for b in cfg.model.tactile.injection_blocks if b < tr.num_layers) or (0,)
    model = dataclasses.replace(cfg.model, transformer=tr,
                                tactile=dataclasses.replace(cfg.model.tactile, injection_blocks=blocks))
    text = dataclasses.replace(cfg.text, dim=tr.text_dim, **(
        {"max_length": args.text_len} if args.text_len else {}))
    codec = cfg.codec if args.vae_dim is None else dataclasses.replace(
        cfg.codec, base_dim=args.vae_dim, decoder_base_dim=args.vae_dim)
    codec = dataclasses.replace(codec, vae_path=None)
    hw = (cfg.height, cfg.width) if args.frame_hw is None else tuple(int(x) for x in args.frame_hw.split("x"))
    return dataclasses.replace(cfg, model=model, text=text, codec=codec, height=hw[0], width=hw[1])


# ------------------------------------------------------------------------------ timing
class Clock:
    """The run's deadline and the current section's."""

    def __init__(self, budget: float):
        self.end = time.monotonic() + budget
        self.section_end = self.end

    def start_section(self, seconds: float) -> None:
        self.section_end = min(self.end, time.monotonic() + seconds)

    def left(self) -> float:
        return self.section_end - time.monotonic()


def sync(device: torch.device) -> None:
    if device.type == "cuda":
        torch.cuda.synchronize(device)


def measure(fn, device, clock: Clock, repeats: int, warmup: int = 1) -> dict:
    """Median seconds of up to ``repeats`` synchronised calls of ``fn`` after ``warmup`` calls;
    stops early once another call would overrun the section (at least one is timed)."""
    for _ in range(warmup):
        fn()
    sync(device)
    times = []
    while len(times) < repeats:
        sync(device)
        t0 = time.perf_counter()
        fn()
        sync(device)
        times.append(time.perf_counter() - t0)
        if clock.left() < statistics.median(times):
            break
    return {"seconds": statistics.median(times), "min_seconds": min(times), "repeats": len(times),
            "warmup": warmup}


def counted_flops(fn) -> float:
    """Matmul FLOPs of one call of ``fn``, counted by torch's FlopCounterMode."""
    from torch.utils.flop_counter import FlopCounterMode

    counter = FlopCounterMode(display=False)
    with counter:
        fn()
    return float(counter.get_total_flops())


def with_floor(result: dict, flop_count: float, peak: float) -> dict:
    """``result`` plus the FLOPs, the compute floor at ``peak`` TFLOP/s and measured / floor."""
    floor = flops.floor_ms(flop_count, peak)
    return {**result, "flops": flop_count, "floor_ms": floor,
            "measured_over_floor": result["seconds"] * 1e3 / floor if floor > 0 else None}


# ------------------------------------------------------------------------------ report
class Report:
    """Runs the sections, each guarded, and rewrites the JSON and Markdown after each one."""

    def __init__(self, out: Path, meta: dict, device: torch.device, clock: Clock):
        self.out, self.device, self.clock = Path(out), device, clock
        self.out.mkdir(parents=True, exist_ok=True)
        self.doc = {"meta": meta, "sections": {}}

    def run(self, name: str, fn, seconds: float, always: bool = False) -> dict | None:
        """``fn()`` -> dict, recorded under ``name`` with status, seconds and peak memory;
        skipped once the run's budget is spent, unless ``always``."""
        entry: dict = {"status": "ok"}
        if not always and self.clock.end - time.monotonic() <= 0:
            entry = {"status": "skipped", "reason": "run budget spent"}
            self._record(name, entry)
            return None
        self.clock.start_section(seconds)
        if self.device.type == "cuda":
            torch.cuda.empty_cache()
            torch.cuda.reset_peak_memory_stats(self.device)
        t0 = time.perf_counter()
        result = None
        self.current = name
        try:
            result = fn()
            entry["result"] = result
        except KeyboardInterrupt:  # the .sh's hard stop (SIGINT): keep what was measured
            entry = {"status": "interrupted", "partial": self.doc["sections"].get(name, {}).get("partial")}
            self._record(name, entry)
            raise
        except Exception as exc:  # one section's failure must not cost the others
            entry = {"status": "error", "error": f"{type(exc).__name__}: {exc}",
                     "traceback": traceback.format_exc(limit=6)[-3000:]}
            if self.device.type == "cuda":
                torch.cuda.empty_cache()
        entry["section_seconds"] = round(time.perf_counter() - t0, 3)
        if self.device.type == "cuda":
            entry["peak_memory_gib"] = torch.cuda.max_memory_allocated(self.device) / 2**30
        self._record(name, entry)
        return result

    def partial(self, result: dict) -> None:
        """Write what the running section measured so far (a long compile may be cut short)."""
        self.doc["sections"][self.current] = {"status": "running", "partial": result}
        self.write()

    def _record(self, name: str, entry: dict) -> None:
        self.doc["sections"][name] = entry
        status = entry["status"] + (f": {entry.get('error') or entry.get('reason')}" if entry["status"] != "ok" else "")
        print(f"[gpu_check] {name}: {status} ({entry.get('section_seconds', 0):.1f} s)", flush=True)
        self.write()

    def write(self) -> None:
        (self.out / "gpu_check.json").write_text(json.dumps(self.doc, indent=2, default=str) + "\n")
        write_markdown(self.doc, self.out / "gpu_check.md")


# ----------------------------------------------------------------------------- context
@dataclasses.dataclass
class Bench:
    """What the sections share: config, model, deployment inputs, options."""

    args: argparse.Namespace
    cfg: object
    device: torch.device
    dtype: torch.dtype
    clock: Clock
    model: object = None
    inputs: object = None
    text: torch.Tensor | None = None
    partial: object = lambda result: None
    """Called with a section's results so far (``Report.partial``)."""

    def sampler_cfg(self, steps: int, guidance: float, cached: bool, batched: bool):
        return dataclasses.replace(self.cfg.sampler, num_inference_steps=steps, guidance_scale=guidance,
                                   use_kv_cache=cached, batch_guidance=batched, seed=0)

    def predict(self, model, scfg):
        from dtwm_model.inference.sampler import DTWMSampler

        return DTWMSampler(scfg)(model, self.inputs, self.text[:1], self.text[1:])

    def forward_call(self):
        """A closure running one full forward (B = 1, every latent frame) of the model."""
        x = self.inputs.model_input(torch.randn_like(self.inputs.reference)).to(self.dtype)
        t = torch.tensor([500.0], device=self.device)
        text = self.text[:1]

        def call():
            with torch.no_grad():
                return self.model(x, t, text, keys.OBSERVED_K, tactile=self.inputs.tactile)
        return call


def section_build(b: Bench) -> dict:
    from benchmarks.sampler import random_inputs, random_model

    t0 = time.perf_counter()
    b.model = random_model(b.cfg, b.device, b.dtype, b.args.seed)
    sync(b.device)
    seconds = time.perf_counter() - t0
    inputs, text = random_inputs(b.cfg, b.device, torch.Generator().manual_seed(b.args.seed))
    b.inputs, b.text = inputs.to(device=b.device, dtype=b.dtype), text.to(b.dtype)
    t, (h, w) = keys.LATENT_FRAMES, b.cfg.token_hw
    return {"seconds": seconds, "parameters": sum(p.numel() for p in b.model.parameters()),
            "blocks": b.cfg.model.transformer.num_layers, "width": b.cfg.model.transformer.inner_dim,
            "frame_hw": [b.cfg.height, b.cfg.width], "latent_hw": list(b.cfg.latent_hw),
            "tokens": t * h * w, "token_grid": [t, h, w], "text_tokens": b.cfg.text.max_length,
            "dtype": str(b.dtype)}


def section_forward(b: Bench) -> dict:
    call = b.forward_call()
    res = measure(call, b.device, b.clock, b.args.repeats)
    analytic = flops.forward_flops(b.cfg, keys.OBSERVED_K)
    res = with_floor(res, analytic["total"], b.args.peak_tflops)
    res["flops_by_part"] = analytic
    res["flops_counted"] = counted_flops(call)
    return res


def section_sdpa(b: Bench) -> dict:
    from torch.nn.attention import SDPBackend, sdpa_kernel

    call, out = b.forward_call(), {}
    total = flops.forward_flops(b.cfg, keys.OBSERVED_K)["total"]
    for name in SDPA_BACKENDS:
        backend = getattr(SDPBackend, name, None)
        if backend is None:
            out[name] = {"available": False, "error": "not in this torch"}
            continue
        if b.clock.left() <= 0:
            out[name] = {"available": None, "skipped": "section budget spent"}
            continue
        try:
            with sdpa_kernel([backend]):
                res = measure(call, b.device, b.clock, b.args.repeats)
            out[name] = {"available": True, **with_floor(res, total, b.args.peak_tflops)}
        except RuntimeError as exc:  # "No available kernel" and its reasons
            out[name] = {"available": False, "error": str(exc).splitlines()[0][:400]}
    return out


def _timed_prediction(b: Bench, model, scfg, warm_steps: int = 1) -> tuple[dict, object]:
    """Median seconds of ``scfg``'s prediction after a ``warm_steps``-step warm-up (the same
    kernels and shapes), with the sampler's own stage timings of the last call."""
    warm = dataclasses.replace(scfg, num_inference_steps=min(warm_steps, scfg.num_inference_steps))
    b.predict(model, warm)
    last = {}

    def call():
        last["out"] = b.predict(model, scfg)
    res = measure(call, b.device, b.clock, b.args.repeats, warmup=0)
    out = last["out"]
    res.update(model_calls=out.timings["model_calls"], cache_seconds=out.timings["cache"],
               denoise_seconds=out.timings["denoise"])
    return res, out


SAMPLER_VARIANTS = {"naive": (False, False), "cached": (True, False), "batched": (False, True),
                    "cached_batched": (True, True)}


def section_sampler(b: Bench) -> dict:
    out, ref = {}, None
    steps, guidance = b.args.steps, b.args.guidance
    branches = 2 if guidance != 1.0 else 1
    for name, (cached, batched) in SAMPLER_VARIANTS.items():
        if b.clock.left() <= 0:
            out[name] = {"skipped": "section budget spent"}
            continue
        res, pred = _timed_prediction(b, b.model, b.sampler_cfg(steps, guidance, cached, batched))
        total = flops.prediction_flops(b.cfg, keys.OBSERVED_K, steps, branches, cached)
        res = with_floor(res, total, b.args.peak_tflops)
        if ref is None:
            ref = pred.latents.float()
        res["max_abs_diff_vs_naive"] = (pred.latents.float() - ref).abs().max().item()
        out[name] = res
    out["steps"], out["guidance"] = steps, guidance
    if "seconds" in out.get("naive", {}) and "seconds" in out.get("cached_batched", {}):
        out["speedup_naive_over_cached_batched"] = out["naive"]["seconds"] / out["cached_batched"]["seconds"]
    return out


def student_model(cfg, teacher):
    """(model, label): the distilled student when ``dtwm_model.training.distill`` provides
    ``benchmark_student(cfg, teacher)``, else the random teacher (the student shares its
    architecture, so its step costs the same)."""
    import importlib
    import importlib.util

    if importlib.util.find_spec("dtwm_model.training.distill") is None:
        return teacher, "random model: dtwm_model.training.distill absent (student has the teacher's architecture)"
    distill = importlib.import_module("dtwm_model.training.distill")
    hook = getattr(distill, "benchmark_student", None)
    if hook is None:
        return teacher, "random model: dtwm_model.training.distill has no benchmark_student(cfg, teacher) hook"
    return hook(cfg, teacher), "student from dtwm_model.training.distill.benchmark_student"


def section_few_step(b: Bench) -> dict:
    model, label = student_model(b.cfg, b.model)
    out = {"model": label, "guidance": "folded into the student: 1 branch, 1 forward per step"}
    for steps in b.args.few_steps:
        if b.clock.left() <= 0:
            out[f"steps_{steps}"] = {"skipped": "section budget spent"}
            continue
        res, _ = _timed_prediction(b, model, b.sampler_cfg(steps, 1.0, True, True))
        total = flops.prediction_flops(b.cfg, keys.OBSERVED_K, steps, 1, True)
        out[f"steps_{steps}"] = with_floor(res, total, b.args.peak_tflops)
    return out


# -------------------------------------------------------------------------------- e2e
class CachedPrompts:
    """Prompt embeddings as the node's prompt cache serves them (random, umt5-xxl's shape)."""

    def __init__(self, cfg, seed: int = 0):
        g = torch.Generator().manual_seed(seed)
        self.table: dict[str, torch.Tensor] = {}
        self.shape, self.g = (cfg.text.max_length, cfg.text.dim), g

    def __call__(self, prompts):
        for p in prompts:
            if p not in self.table:
                self.table[p] = torch.randn(self.shape, generator=self.g)
        return torch.stack([self.table[p] for p in prompts])


def random_window(cfg, seed: int = 0, hw: tuple[int, int] | None = None):
    """An observed window of K + 1 random frames at the model resolution (or ``hw``), hands
    on-screen."""
    import numpy as np

    from dtwm_data.window import ObservedWindow

    rng, n = np.random.default_rng(seed), keys.OBSERVE_FRAMES
    joints = np.zeros((n, 2, 21, 3), np.float32)
    joints[..., 0] = rng.uniform(-0.1, 0.1, (n, 2, 21))
    joints[..., 1] = rng.uniform(-0.05, 0.1, (n, 2, 21))
    joints[..., 2] = rng.uniform(0.35, 0.5, (n, 2, 21))
    return ObservedWindow(
        frames=rng.integers(0, 256, (n, *(hw or (cfg.height, cfg.width)), 3), dtype=np.uint8),
        pressure=rng.uniform(0, 1, (n, 2, 21, 21)).astype(np.float32),
        pressure_missing=np.zeros((n, 2), bool), joints=joints, joints_valid=np.ones((n, 2), bool),
        joints_missing=np.zeros((n, 2), bool), stamps=np.arange(n) / keys.FPS, period=1 / keys.FPS,
        task="pick up the cup")


def e2e_predictor(b: Bench):
    import numpy as np

    from dtwm_data.channels import ChannelStats, layout
    from dtwm_model.inference.predictor import Predictor
    from dtwm_model.network.codec import build_codec

    codec = build_codec(b.cfg.codec).to(b.device)
    if b.cfg.codec.kind == "wan":
        codec.vae.to(b.dtype)
    stats = ChannelStats(mean={h: np.full(layout(h).num_channels, 0.4) for h in keys.HANDS},
                         std={h: np.full(layout(h).num_channels, 0.3) for h in keys.HANDS})
    return Predictor(dataclasses.replace(b.cfg), b.model, codec, CachedPrompts(b.cfg), stats, b.device)


E2E_SETTINGS = {"paper_30_steps_cfg": None, "few_step_1": 1, "few_step_4": 4}


def section_e2e(b: Bench) -> dict:
    predictor, window, out = e2e_predictor(b), random_window(b.cfg), {}
    for name, steps in E2E_SETTINGS.items():
        if b.args.e2e is not None and name not in b.args.e2e:
            continue
        if b.clock.left() <= 0:
            out[name] = {"skipped": "section budget spent"}
            continue
        if steps is None:
            predictor.configure(num_inference_steps=b.args.steps, guidance_scale=b.args.guidance,
                                use_kv_cache=True, batch_guidance=True, seed=0)
        else:
            predictor.configure(num_inference_steps=steps, guidance_scale=1.0, use_kv_cache=True,
                                batch_guidance=True, seed=0)
        last = {}

        def call():
            last["p"] = predictor.predict(window)
        first = time.perf_counter()
        total_flops = counted_flops(call)  # the warm-up call, counted
        first = time.perf_counter() - first
        res = measure(call, b.device, b.clock, b.args.repeats, warmup=0)
        res["warmup_seconds"] = first  # includes the FLOP counter's overhead
        res["stages"] = {k: v for k, v in last["p"].timings.items()}
        res["frames"] = list(last["p"].frames.shape)
        out[name] = with_floor(res, total_flops, b.args.peak_tflops)
        out[name]["flops_note"] = "counted (FlopCounterMode): VAE encode/decode + transformer"
    return out


# ---------------------------------------------------------------------------- compile
def _compile_blocks(model, backend: str, on: bool) -> None:
    """``torch.compile`` every block in place (``nn.Module.compile``), or undo it."""
    for block in model.transformer.blocks:
        if on:
            block.compile(backend=backend, dynamic=False)
        else:
            block._compiled_call_impl = None


def _first_and_steady(b: Bench, fn) -> dict:
    """Seconds of the first call (tracing + compiling + running) and of steady calls."""
    sync(b.device)
    t0 = time.perf_counter()
    fn()
    sync(b.device)
    first = time.perf_counter() - t0
    res = measure(fn, b.device, b.clock, b.args.repeats, warmup=0)
    return {**res, "first_call_seconds": first, "compile_seconds": max(first - res["seconds"], 0.0)}


def section_compile(b: Bench) -> dict:
    import torch._dynamo

    # the processors' layer index and cache mode are guarded on: one graph per block and mode
    torch._dynamo.config.cache_size_limit = max(torch._dynamo.config.cache_size_limit,
                                                4 * b.cfg.model.transformer.num_layers)
    torch._dynamo.config.accumulated_cache_size_limit = max(
        torch._dynamo.config.accumulated_cache_size_limit, 16 * b.cfg.model.transformer.num_layers)
    call = b.forward_call()
    scfg = b.sampler_cfg(b.args.steps, b.args.guidance, True, True)
    out = {"backend": b.args.compile_backend, "scope": "every transformer block (nn.Module.compile)"}
    out["eager_forward"] = measure(call, b.device, b.clock, b.args.repeats)
    _compile_blocks(b.model, b.args.compile_backend, True)
    try:
        out["compiled_forward"] = _first_and_steady(b, call)
        out["forward_speedup"] = out["eager_forward"]["seconds"] / out["compiled_forward"]["seconds"]
        b.partial(out)
        if b.clock.left() > 0:
            out["compiled_prediction"] = _first_and_steady(b, lambda: b.predict(b.model, scfg))
            out["compiled_prediction"]["steps"] = b.args.steps
        else:
            out["compiled_prediction"] = {"skipped": "section budget spent"}
    finally:
        _compile_blocks(b.model, b.args.compile_backend, False)
        torch._dynamo.reset()
    return out


# ------------------------------------------------------------------------------- main
def environment(device: torch.device) -> dict:
    import diffusers
    import transformers

    env = {"torch": torch.__version__, "cuda": torch.version.cuda, "diffusers": diffusers.__version__,
           "transformers": transformers.__version__, "device": str(device),
           "started_utc": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime())}
    if device.type == "cuda":
        props = torch.cuda.get_device_properties(device)
        env.update(device_name=props.name, memory_gib=props.total_memory / 2**30,
                   capability=f"{props.major}.{props.minor}",
                   sdpa_flags={"flash": torch.backends.cuda.flash_sdp_enabled(),
                               "mem_efficient": torch.backends.cuda.mem_efficient_sdp_enabled(),
                               "cudnn": torch.backends.cuda.cudnn_sdp_enabled(),
                               "math": torch.backends.cuda.math_sdp_enabled()})
    return env


RUNNERS = {"forward": section_forward, "sdpa": section_sdpa, "sampler": section_sampler,
           "few_step": section_few_step, "e2e": section_e2e, "compile": section_compile}


def main(argv=None) -> int:
    args = parse_args(argv)
    device = torch.device(args.device)
    if device.type == "cuda" and not torch.cuda.is_available():
        print("gpu_check: no CUDA device visible (use --device cpu for a smoke run)", file=sys.stderr)
        return 2
    dtype = getattr(torch, args.dtype) if args.dtype else (torch.bfloat16 if device.type == "cuda" else torch.float32)
    cfg = reduced_config(args)
    clock = Clock(args.budget)
    meta = {"env": environment(device), "args": {k: str(v) for k, v in vars(args).items()},
            "peak_tflops": args.peak_tflops, "observed_k": keys.OBSERVED_K,
            "full_size": args.config == "full" and not any(
                getattr(args, k) is not None for k in ("layers", "heads", "head_dim", "ffn_dim",
                                                       "text_dim", "text_len", "vae_dim", "frame_hw"))}
    report = Report(args.out, meta, device, clock)
    bench = Bench(args, cfg, device, dtype, clock, partial=report.partial)
    if report.run("build", lambda: section_build(bench), args.budget, always=True) is None:
        return 1
    try:
        for name in SECTIONS[1:]:
            if name in args.sections:
                report.run(name, lambda: RUNNERS[name](bench), SHARES[name] * args.budget)
    except KeyboardInterrupt:
        print("[gpu_check] interrupted; the JSON holds every finished section", file=sys.stderr)
        return 130
    peaks = [e["peak_memory_gib"] for e in report.doc["sections"].values() if "peak_memory_gib" in e]
    report.doc["meta"]["peak_memory_gib"] = max(peaks) if peaks else None
    report.doc["meta"]["finished_utc"] = time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime())
    report.write()
    print(f"[gpu_check] wrote {args.out / 'gpu_check.json'} and {args.out / 'gpu_check.md'}")
    failed = [n for n, e in report.doc["sections"].items() if e["status"] == "error"]
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
