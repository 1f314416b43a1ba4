"""LPIPS with the AlexNet backbone and the calibrated linear head, without any download.

The ``lpips`` package ships its calibrated linear head (``lpips/weights/v0.1/alex.pth``) but
asks torchvision for the ImageNet AlexNet backbone, which torchvision would download. Here the
network is always built with a random trunk (torchvision ``weights=None``: no network access),
and the real trunk is then loaded from torchvision's cache file ``alexnet-owt-7be5be79.pth``
(``$TORCH_HOME/hub/checkpoints``, default ``~/.cache/torch/hub/checkpoints``) or a path the user
gives. When it is absent, :class:`LPIPSWeightsMissing` names the file and where to put it.

A metric built with ``random_backbone=True`` (tests, benchmarks) reports itself as
``lpips_random_backbone``: every score column it produces carries that suffix, so nothing
computed without the real weights can pass for an LPIPS figure.
"""

from __future__ import annotations

import hashlib
import warnings
from pathlib import Path

import numpy as np
import torch

from .scores import RANDOM_SUFFIX

ALEXNET_FILE = "alexnet-owt-7be5be79.pth"
ALEXNET_SHA256_PREFIX = "7be5be79"  # torchvision names its files by their sha256 prefix
# torchvision AlexNet ``features`` indices of the conv layers, and the lpips slice holding each
_CONV_SLICE = {0: 1, 3: 2, 6: 3, 8: 4, 10: 5}


class LPIPSWeightsMissing(FileNotFoundError):
    """The AlexNet ImageNet weights (or the lpips linear head) are not on disk."""


def torchvision_checkpoint_dir() -> Path:
    """Where torchvision caches downloaded weights: ``torch.hub.get_dir()/checkpoints``
    (``$TORCH_HOME/hub/checkpoints``; default ``~/.cache/torch/hub/checkpoints``)."""
    return Path(torch.hub.get_dir()) / "checkpoints"


def _missing_message(looked: Path) -> str:
    return (
        f"LPIPS needs the torchvision AlexNet ImageNet weights '{ALEXNET_FILE}' (233 MB), not "
        f"found at {looked}. Nothing is downloaded here: copy the file from a machine with "
        f"torchvision's cache (https://download.pytorch.org/models/{ALEXNET_FILE}) into "
        f"{torchvision_checkpoint_dir()} (set TORCH_HOME to use another cache) or pass its path "
        f"with --alexnet-weights."
    )


def find_alexnet_weights(path: str | Path | None = None) -> Path:
    """The AlexNet weights file: ``path`` (a file, or a folder holding ``ALEXNET_FILE``), else
    torchvision's cache. Raises :class:`LPIPSWeightsMissing` naming the file and where to put it."""
    if path is not None:
        p = Path(path).expanduser()
        candidate = p / ALEXNET_FILE if p.is_dir() else p
    else:
        candidate = torchvision_checkpoint_dir() / ALEXNET_FILE
    if not candidate.is_file():
        raise LPIPSWeightsMissing(_missing_message(candidate))
    return candidate


def lpips_head_path() -> Path:
    """The calibrated AlexNet linear head shipped inside the installed ``lpips`` package."""
    import lpips

    path = Path(lpips.__file__).parent / "weights" / "v0.1" / "alex.pth"
    if not path.is_file() or path.stat().st_size < 1000:
        raise LPIPSWeightsMissing(
            f"the lpips package's calibrated linear head {path} is missing or truncated; "
            f"reinstall lpips==0.1.4 (its wheel ships the file)"
        )
    return path


def _sha256_prefix(path: Path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 22), b""):
            h.update(block)
    return h.hexdigest()[: len(ALEXNET_SHA256_PREFIX)]


def _build_lpips(random_seed: int):
    """lpips.LPIPS(alex) with its packaged linear head and a random trunk: torchvision is
    called with ``weights=None``, so no download can start. The seed fixes the random trunk
    without touching the caller's global generator."""
    import lpips

    lpips_head_path()
    with torch.random.fork_rng(devices=[]), warnings.catch_warnings():
        torch.manual_seed(random_seed)
        warnings.simplefilter("ignore", UserWarning)  # torchvision's 'pretrained' deprecation
        model = lpips.LPIPS(pretrained=True, net="alex", pnet_rand=True, verbose=False)
    return model.eval()


def _load_trunk(model, weights: Path, verify_hash: bool) -> None:
    if verify_hash and _sha256_prefix(weights) != ALEXNET_SHA256_PREFIX:
        raise ValueError(
            f"{weights} is not torchvision's AlexNet ImageNet checkpoint (its sha256 does not "
            f"start with {ALEXNET_SHA256_PREFIX}); LPIPS figures need exactly those weights"
        )
    state = torch.load(weights, map_location="cpu", weights_only=True)
    loaded = 0
    for index, slice_no in _CONV_SLICE.items():
        conv = getattr(model.net, f"slice{slice_no}")._modules[str(index)]
        for param in ("weight", "bias"):
            key = f"features.{index}.{param}"
            if key not in state or state[key].shape != getattr(conv, param).shape:
                raise ValueError(f"{weights}: '{key}' missing or of the wrong shape for AlexNet")
            getattr(conv, param).data.copy_(state[key])
            loaded += 1
    assert loaded == 2 * len(_CONV_SLICE)


class LPIPSMetric:
    """Per-frame LPIPS (AlexNet, calibrated linear head, inputs in [-1, 1]).

    ``LPIPSMetric()`` loads the real trunk (raising :class:`LPIPSWeightsMissing` without it);
    ``LPIPSMetric(random_backbone=True)`` uses a seeded random trunk and names its scores
    ``lpips_random_backbone`` (for tests and speed measurements only).
    """

    def __init__(
        self,
        weights: str | Path | None = None,
        *,
        random_backbone: bool = False,
        seed: int = 0,
        device: str | torch.device = "cpu",
        batch: int = 12,
        verify_hash: bool = True,
    ):
        self.random_backbone = bool(random_backbone)
        self.device = torch.device(device)
        self.batch = int(batch)
        self.model = _build_lpips(seed)
        if not self.random_backbone:
            self.weights_path = find_alexnet_weights(weights)
            _load_trunk(self.model, self.weights_path, verify_hash)
        else:
            self.weights_path = None
        self.model.to(self.device)

    @property
    def suffix(self) -> str:
        """'' for the real metric, '_random_backbone' otherwise; appended to every column name."""
        return RANDOM_SUFFIX if self.random_backbone else ""

    @property
    def name(self) -> str:
        return "lpips" + self.suffix

    def _to_tensor(self, frames: np.ndarray) -> torch.Tensor:
        # (T, H, W, 3) uint8 -> (T, 3, H, W) float in [-1, 1]
        t = torch.from_numpy(np.ascontiguousarray(frames)).to(self.device)
        return t.permute(0, 3, 1, 2).float().div_(127.5).sub_(1.0)

    def _features(self, frames: np.ndarray) -> list[torch.Tensor]:
        import lpips

        x = self.model.scaling_layer(self._to_tensor(frames))
        return [lpips.normalize_tensor(f) for f in self.model.net.forward(x)]

    def _distance(self, fa: list[torch.Tensor], fb: list[torch.Tensor]) -> torch.Tensor:
        total = 0.0
        for k, (a, b) in enumerate(zip(fa, fb)):
            # (T, C, h, w) -> linear head (T, 1, h, w) -> spatial mean (T,)
            total = total + self.model.lins[k]((a - b) ** 2).mean(dim=(1, 2, 3))
        return total

    @torch.inference_mode()
    def distances(self, reference: np.ndarray, candidates: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
        """Per-frame LPIPS of each candidate ``(T, H, W, 3)`` uint8 against ``reference``.

        The reference features are computed once per batch and shared by all candidates (the
        prediction and its blurred versions), which is what makes the blur check cheap.
        """
        for name, c in candidates.items():
            if c.shape != reference.shape:
                raise ValueError(f"LPIPS candidate '{name}' {c.shape} != reference {reference.shape}")
        out = {name: np.empty(len(reference), dtype=np.float64) for name in candidates}
        for s in range(0, len(reference), self.batch):
            ref = self._features(reference[s : s + self.batch])
            for name, c in candidates.items():
                d = self._distance(self._features(c[s : s + self.batch]), ref)
                out[name][s : s + len(d)] = d.double().cpu().numpy()
        return out

    def __call__(self, pred: np.ndarray, gt: np.ndarray) -> np.ndarray:
        """Per-frame LPIPS ``(T,)`` of ``pred`` against ``gt`` (both ``(T, H, W, 3)`` uint8)."""
        return self.distances(gt, {"pred": pred})["pred"]

