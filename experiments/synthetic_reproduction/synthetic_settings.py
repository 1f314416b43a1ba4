"""What determines the synthetic reproduction: its models and ``Settings`` (``manifest.json``).

``reproduce_synthetic`` runs the experiment these settings describe; a finished experiment's
manifest rebuilds them (``Settings.from_manifest``) for ``--analysis-only``.
"""

from __future__ import annotations

import dataclasses
import json
from dataclasses import dataclass
from pathlib import Path

from dtwm_data.config_base import ConfigBase
from experiments.synthetic_reproduction.stage_runner import rel as _rel

TRAINED_MANY = ("dtwm", "control")  # trained --runs times
TRAINED_ONCE = ("touchworld", "vtwm", "feelworld", "taxel_contact", "contact_bit")  # --variant-runs
PATHWAY_OFF = "pathway_off"  # DTWM checkpoints evaluated with lambda = 0
VARIANTS = (*TRAINED_MANY, *TRAINED_ONCE, PATHWAY_OFF)
EVAL_SPLIT = "session_heldout"
POWER_SEEDS = 5  # the seeds of DTWM and control: the power section plans for at least these
BLUR_SIGMA = 3.0  # the paper's widest blur of the PSNR/SSIM sanity check (claims: psnr_blur3)
STRATUM_SPLITS = {"touch_relevant": "Touch-relevant clips", "nothing_happens": "Nothing happens"}
LABELS = {
    "dtwm": "DTWM (ours)", "control": "Vision-only baseline (control)", "touchworld": "TouchWorld",
    "vtwm": "VT-WM", "feelworld": "FeelWorld", "taxel_contact": "per-taxel contact, no force",
    "contact_bit": "one contact bit per hand", PATHWAY_OFF: "pathway disabled at inference",
}



# ------------------------------------------------------------------------------ settings
@dataclass
class Settings(ConfigBase):
    """Everything that determines the experiment (written to ``manifest.json``)."""

    out: Path
    """Results folder (small, committable files only)."""
    work: Path
    """Corpus, clips, checkpoints and evaluation shards."""
    episodes: int = 60
    """Synthetic episodes."""
    seed: int = 0
    """Corpus and splits seed; run r of every variant uses seed + r - 1."""
    budget_steps: int | None = None
    """Optimizer steps per run, the same for every variant (None: the tiny preset's max_steps)."""
    runs: int = 5
    """Runs (seeds) of DTWM and of the control."""
    variant_runs: int = 3
    """Runs (seeds) of every other trained variant."""
    variants: tuple[str, ...] = VARIANTS
    """Models of the experiment (pathway_off needs dtwm: it is DTWM's checkpoints at lambda 0)."""
    batch_size: int = 2
    """Clips per optimizer step (the paper's 2)."""
    eval_clips: int = 40
    """At most this many held-out clips evaluated (``dtwm splits --session-heldout-max-clips``)."""
    sample_steps: int | None = None
    """Sampling steps (None: the sampler preset's 30)."""
    guidance: float | None = None
    """Guidance scale (None: the checkpoint's sampler preset)."""
    eval_seed: int = 0
    """Evaluation noise seed, the same for every model."""
    threads: int = 2
    """CPU threads per command."""
    jobs: int = 1
    """Trainings (then evaluations) run at once, each with ``threads`` threads: for machines with
    more cores than one command uses well. On this 2-core machine two 1-thread trainings at once
    (0.26 s per step each) matched one 2-thread training after another (0.135 s per step)."""
    alexnet_weights: str | None = None
    """alexnet-owt-7be5be79.pth for real LPIPS (None: found in the torch hub folder, or the
    random-trunk stand-in)."""
    frames_per_episode: str = "150:400"
    """Synthetic episode length LO:HI."""
    synth_args: tuple[str, ...] = ()
    """Further ``dtwm synth`` options, passed through (the world's own settings)."""
    blur_check: bool = True
    """DTWM's evaluations also score the prediction blurred with sigma 3."""

    def __post_init__(self):
        self.variants = tuple(self.variants)
        self.synth_args = tuple(self.synth_args)
        unknown = set(self.variants) - set(VARIANTS)
        if unknown:
            raise ValueError(f"unknown variants {sorted(unknown)}; known: {', '.join(VARIANTS)}")
        if PATHWAY_OFF in self.variants and "dtwm" not in self.variants:
            raise ValueError("pathway_off evaluates DTWM's checkpoints: add dtwm to --variants")
        if self.runs < 1 or self.variant_runs < 1 or self.eval_clips < 2 or self.episodes < 4:
            raise ValueError("need --runs >= 1, --variant-runs >= 1, --eval-clips >= 2, --episodes >= 4")
        if self.jobs < 1 or self.threads < 1:
            raise ValueError(f"need --jobs >= 1 and --threads >= 1, got {self.jobs} and {self.threads}")
        if self.budget_steps is not None and self.budget_steps < 1:
            raise ValueError(f"--budget-steps must be >= 1, got {self.budget_steps}")

    def steps(self) -> int:
        if self.budget_steps is not None:
            return self.budget_steps
        from dtwm_model.network.pipeline_config import DTWMConfig

        return DTWMConfig.tiny().train.max_steps

    def run_seed(self, run: int) -> int:
        return self.seed + run - 1

    def runs_of(self, variant: str) -> int:
        return self.runs if variant in TRAINED_MANY or variant == PATHWAY_OFF else self.variant_runs

    def trained(self) -> list[tuple[str, int]]:
        """(variant, run) of every training run, seed by seed."""
        wanted = [v for v in (*TRAINED_MANY, *TRAINED_ONCE) if v in self.variants]
        top = max(self.runs, self.variant_runs)
        return [(v, r) for r in range(1, top + 1) for v in wanted if r <= self.runs_of(v)]

    def evaluations(self) -> list[tuple[str, str, int, dict]]:
        """(model name, trained variant, run, sampler settings) of every evaluation."""
        ev = [(v, v, r, {}) for v, r in self.trained()]
        if PATHWAY_OFF in self.variants:
            ev += [(PATHWAY_OFF, "dtwm", r, {"tactile_scale": 0}) for r in range(1, self.runs + 1)]
        return ev

    def sampler_settings(self) -> dict:
        s = {}
        if self.sample_steps is not None:
            s["num_inference_steps"] = self.sample_steps
        if self.guidance is not None:
            s["guidance_scale"] = self.guidance
        return s

    def to_dict(self) -> dict:
        """ConfigBase's, with repository paths relative and the step budget in effect."""
        d = {k: (_rel(v) if isinstance(v, Path) else v) for k, v in super().to_dict().items()}
        d["budget_steps"] = self.steps()
        return d

    @classmethod
    def from_manifest(cls, path: Path, out: Path, work: Path) -> "Settings":
        """The settings a finished experiment recorded (``--analysis-only``). Fields the first
        driver did not record take what it did: other variants once, no blur check."""
        d = json.loads(Path(path).read_text())["settings"]
        d = {**{"variant_runs": 1, "blur_check": False}, **d, "out": out, "work": work}
        known = {f.name for f in dataclasses.fields(cls)}
        return cls(**{k: v for k, v in d.items() if k in known})
