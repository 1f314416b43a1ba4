"""Frozen text encoder (umt5-xxl through transformers) with an on-disk prompt-embedding cache.

DTWM's prompts come from one fixed template (``keys.instruction_for_task``) plus the negative
prompt "bad detailed", so a corpus has a few hundred distinct prompts at most. Every prompt is
encoded once per encoder and stored under ``<cache_dir>/<encoder id>/<sha256(prompt)>.safetensors``;
the encoder itself is loaded lazily, only when a prompt is missing from the cache, so a
deployment whose prompts are all cached never loads the 11 GB umt5-xxl at all.

Bounds: the in-memory cache is an LRU of ``memory_entries`` prompts; the disk
cache is capped at ``disk_bytes`` over the whole cache folder, least recently used file
evicted first (a disk hit refreshes the file's mtime); a prompt longer than
``MAX_PROMPT_CHARS`` (the task cap ``keys.MAX_TASK_CHARS`` plus the instruction template) is
refused with a ValueError. A cache folder that cannot be written (``$DTWM_CACHE`` or ``$HOME``
read-only, a full disk) is not an error: a warning is logged once, ``disk_error`` says why,
and prompts are cached in memory only; an unreadable cache file is a miss (re-encoded).

Embeddings follow the Wan pipelines: tokens padded/truncated to ``max_length`` (512), the
encoder's last hidden state kept for the real tokens and zeroed on padding.

The tiny configuration uses the same ``UMT5EncoderModel`` class at random init with
``WordHashTokenizer``: no sentencepiece model exists offline, so words (lower-cased runs of
letters/digits) map to ids by a stable hash (blake2b) into ``[2, vocab_size)``; 0 is padding
and 1 the end-of-sequence token, as in T5. It is deterministic across processes and machines.
"""

from __future__ import annotations

import hashlib
import json
import logging
import os
import re
from collections import OrderedDict
from pathlib import Path
from typing import Any, Callable

import torch

from dtwm_data import keys
from dtwm_data.config_base import config_to_dict

from .pipeline_config import TextConfig

__all__ = ["WordHashTokenizer", "PromptEncoder", "default_cache_dir", "build_tiny_umt5",
           "MAX_PROMPT_CHARS"]

log = logging.getLogger(__name__)

MAX_PROMPT_CHARS = keys.MAX_TASK_CHARS + len(keys.INSTRUCTION_TEMPLATE)
"""Longest prompt encoded: the longest accepted task inside the instruction template."""
MEMORY_ENTRIES = 256
"""Default in-memory LRU size: a corpus has a few hundred distinct prompts at most."""
DISK_BYTES = 512 * 2**20
"""Default disk cap: ~1,000 umt5-xxl prompts of 30 tokens (4096 x 4 bytes per token)."""

_WORD = re.compile(r"[a-z0-9]+")


class WordHashTokenizer:
    """Deterministic word -> id tokenizer for the tiny UMT5 (ids 0 = pad, 1 = eos)."""

    pad_token_id = 0
    eos_token_id = 1

    def __init__(self, vocab_size: int):
        if vocab_size < 16:
            raise ValueError(f"WordHashTokenizer: vocab_size {vocab_size} < 16")
        self.vocab_size = vocab_size

    def word_id(self, word: str) -> int:
        digest = hashlib.blake2b(word.encode(), digest_size=8).digest()
        return 2 + int.from_bytes(digest, "little") % (self.vocab_size - 2)

    def __call__(self, prompts: list[str], max_length: int) -> dict[str, torch.Tensor]:
        ids = torch.zeros(len(prompts), max_length, dtype=torch.long)
        for row, prompt in enumerate(prompts):
            tokens = [self.word_id(w) for w in _WORD.findall(prompt.lower())][: max_length - 1]
            tokens.append(self.eos_token_id)
            ids[row, : len(tokens)] = torch.tensor(tokens)
        return {"input_ids": ids, "attention_mask": (ids != self.pad_token_id).long()}


def default_cache_dir() -> Path:
    """``$DTWM_CACHE/text`` or ``~/.cache/dtwm/text``."""
    root = os.environ.get("DTWM_CACHE") or Path.home() / ".cache" / "dtwm"
    return Path(root) / "text"


def build_tiny_umt5(cfg: TextConfig):
    """Random-init ``UMT5EncoderModel`` of a tiny TextConfig, seeded by ``cfg.seed``."""
    from .library_imports import UMT5Config, UMT5EncoderModel

    conf = UMT5Config(vocab_size=cfg.vocab_size, d_model=cfg.dim, d_kv=cfg.d_kv, d_ff=cfg.d_ff,
                      num_layers=cfg.num_layers, num_heads=cfg.num_heads, pad_token_id=0,
                      eos_token_id=1, decoder_start_token_id=0)
    with torch.random.fork_rng(devices=[]):
        torch.manual_seed(cfg.seed)
        model = UMT5EncoderModel(conf)
    return model.eval().requires_grad_(False)


def _clean(prompt: str) -> str:
    return " ".join(prompt.split())


class PromptEncoder:
    """Prompts -> (B, max_length, dim) float32 embeddings, through the on-disk cache.

    ``encoder`` / ``tokenizer`` may be given (tests); otherwise they load on first need: from
    ``encoder_factory`` when given (the tiny model restored from a checkpoint, whose ``weights``
    then give the cache identity without building it), else umt5 from ``cfg.encoder_path``, tiny
    from ``cfg.seed``. ``memory_entries`` / ``disk_bytes`` bound the two caches (module docstring).
    """

    def __init__(self, cfg: TextConfig, encoder=None, tokenizer=None, device: str | torch.device = "cpu",
                 cache_dir: str | Path | None = None, use_disk_cache: bool = True,
                 memory_entries: int = MEMORY_ENTRIES, disk_bytes: int = DISK_BYTES, *,
                 encoder_factory: Callable[[], Any] | None = None,
                 weights: dict[str, torch.Tensor] | None = None):
        if memory_entries < 1 or disk_bytes < 0:
            raise ValueError(f"PromptEncoder: memory_entries must be >= 1 and disk_bytes >= 0, "
                             f"got {memory_entries}, {disk_bytes}")
        self.cfg = cfg
        self.device = torch.device(device)
        self._encoder, self._tokenizer = encoder, tokenizer
        self.use_disk_cache = use_disk_cache
        self.cache_dir = Path(cache_dir or cfg.cache_dir or default_cache_dir())
        self.memory_entries, self.disk_bytes = memory_entries, disk_bytes
        self._memory: OrderedDict[str, torch.Tensor] = OrderedDict()
        self._factory = encoder_factory
        # the identity hashes the weights; given them, it needs no encoder (nor transformers)
        self._id: str | None = None if weights is None else self._compute_id(weights)
        self.encoder_calls = 0  # prompts actually run through the encoder (cache misses)
        self.disk_error: str | None = None
        """Why the disk cache is not written (None while it works); memory caching goes on."""

    # ------------------------------------------------------------------------- identity
    @property
    def encoder_id(self) -> str:
        """Identity of the encoder's outputs: what the cache is keyed by (with the prompt)."""
        if self._id is None:
            self._id = self._compute_id()
        return self._id

    def _compute_id(self, weights: dict[str, torch.Tensor] | None = None) -> str:
        h = hashlib.sha256()
        h.update(json.dumps({k: v for k, v in config_to_dict(self.cfg).items() if k != "cache_dir"},
                            sort_keys=True).encode())
        if self.cfg.kind == "tiny" or not self.cfg.encoder_path:
            # tiny (or handed-in, folder-less) encoders: hash the weights themselves
            state = self.encoder.state_dict() if weights is None else weights
            for name, tensor in sorted(state.items()):
                h.update(name.encode())
                h.update(tensor.detach().float().cpu().numpy().tobytes())
        else:
            folder = self._encoder_folder()
            for f in sorted(folder.iterdir()):
                if f.is_file():
                    h.update(f"{f.name}:{f.stat().st_size}:{int(f.stat().st_mtime)}".encode())
        return f"{self.cfg.kind}-{h.hexdigest()[:16]}"

    # ------------------------------------------------------------------------- loading
    def _encoder_folder(self) -> Path:
        path = self.cfg.encoder_path
        if not path or not (Path(path) / "config.json").is_file():
            raise FileNotFoundError(
                f"umt5-xxl text encoder not found at {path!r}: pass a folder in transformers format "
                f"(config.json + model*.safetensors), e.g. text_encoder/ of Wan-AI/Wan2.2-TI2V-5B-Diffusers, "
                f"as text.encoder_path (or --text-encoder PATH)")
        return Path(path)

    def _tokenizer_folder(self) -> Path:
        candidates = [self.cfg.tokenizer_path, self.cfg.encoder_path,
                      self.cfg.encoder_path and str(Path(self.cfg.encoder_path).parent / "tokenizer")]
        names = ("tokenizer.json", "spiece.model", "tokenizer_config.json")
        for c in candidates:
            if c and any((Path(c) / n).is_file() for n in names):
                return Path(c)
        raise FileNotFoundError(
            f"umt5 tokenizer not found (tried {[c for c in candidates if c]}): put tokenizer.json or "
            f"spiece.model (google/umt5-xxl) in a folder and pass it as text.tokenizer_path")

    @property
    def encoder(self):
        if self._encoder is None:
            if self._factory is not None:
                self._encoder = self._factory()
            elif self.cfg.kind == "tiny":
                self._encoder = build_tiny_umt5(self.cfg)
            else:
                from .library_imports import UMT5EncoderModel

                self._encoder = UMT5EncoderModel.from_pretrained(
                    str(self._encoder_folder()), dtype=getattr(torch, self.cfg.dtype)
                ).eval().requires_grad_(False)
            self._encoder.to(self.device)
        return self._encoder

    @property
    def tokenizer(self):
        if self._tokenizer is None:
            if self.cfg.kind == "tiny":
                self._tokenizer = WordHashTokenizer(self.cfg.vocab_size)
            else:
                from transformers import AutoTokenizer

                self._tokenizer = AutoTokenizer.from_pretrained(str(self._tokenizer_folder()))
        return self._tokenizer

    # -------------------------------------------------------------------------- encode
    def _cache_path(self, prompt: str) -> Path:
        digest = hashlib.sha256(prompt.encode()).hexdigest()
        return self.cache_dir / self.encoder_id / f"{digest}.safetensors"

    @torch.no_grad()
    def _run_encoder(self, prompts: list[str]) -> list[torch.Tensor]:
        if isinstance(self.tokenizer, WordHashTokenizer):
            tok = self.tokenizer(prompts, self.cfg.max_length)
        else:
            tok = self.tokenizer(prompts, padding="max_length", max_length=self.cfg.max_length,
                                 truncation=True, add_special_tokens=True, return_attention_mask=True,
                                 return_tensors="pt")
        ids, mask = tok["input_ids"].to(self.device), tok["attention_mask"].to(self.device)
        hidden = self.encoder(input_ids=ids, attention_mask=mask).last_hidden_state.float().cpu()
        self.encoder_calls += len(prompts)
        lengths = mask.gt(0).sum(1).tolist()
        return [hidden[i, :n].clone() for i, n in enumerate(lengths)]  # real tokens only

    def _remember(self, prompt: str, embeds: torch.Tensor) -> None:
        self._memory[prompt] = embeds
        self._memory.move_to_end(prompt)
        while len(self._memory) > self.memory_entries:
            self._memory.popitem(last=False)

    def _lookup(self, prompt: str) -> torch.Tensor | None:
        if prompt in self._memory:
            self._memory.move_to_end(prompt)
            return self._memory[prompt]
        path = self._cache_path(prompt)
        if not (self.use_disk_cache and path.is_file()):
            return None
        from safetensors import SafetensorError
        from safetensors.torch import load_file

        try:
            embeds = load_file(str(path))["embeds"]
        except (OSError, KeyError, SafetensorError) as exc:
            log.warning("prompt cache file %s unreadable (%s); encoding the prompt again", path, exc)
            return None
        try:
            os.utime(path)  # most recently used: evicted last
        except OSError:
            pass
        self._remember(prompt, embeds)
        return embeds

    def _store(self, prompt: str, embeds: torch.Tensor) -> None:
        self._remember(prompt, embeds)
        if not self.use_disk_cache or self.disk_error is not None:
            return
        path = self._cache_path(prompt)
        try:
            self._write(path, prompt, embeds)
            self._evict(keep=path)
        except OSError as exc:
            self.disk_error = (f"prompt cache {self.cache_dir} not writable ({exc}); prompts are "
                               f"cached in memory only")
            log.warning(self.disk_error)

    @staticmethod
    def _write(path: Path, prompt: str, embeds: torch.Tensor) -> None:
        from safetensors.torch import save_file

        path.parent.mkdir(parents=True, exist_ok=True)
        tmp = path.with_suffix(f".tmp{os.getpid()}")
        try:
            save_file({"embeds": embeds.contiguous()}, str(tmp), metadata={"prompt": prompt[:1000]})
            os.replace(tmp, path)  # atomic: concurrent readers never see half a file
        finally:
            tmp.unlink(missing_ok=True)

    def _evict(self, keep: Path) -> None:
        """Delete least recently used cache files until the folder holds ``disk_bytes``."""
        files = []
        for f in self.cache_dir.glob("*/*.safetensors"):
            try:
                st = f.stat()
            except OSError:  # deleted meanwhile by another process
                continue
            files.append((st.st_mtime, st.st_size, f))
        total = sum(size for _, size, _ in files)
        for _, size, f in sorted(files, key=lambda x: x[0]):
            if total <= self.disk_bytes:
                break
            if f != keep:
                f.unlink(missing_ok=True)
                total -= size

    def token_embeddings(self, prompts: list[str]) -> list[torch.Tensor]:
        """Per prompt, the (n_tokens, dim) embeddings of its real tokens (cached).

        Raises:
            ValueError: a prompt longer than ``MAX_PROMPT_CHARS``.
        """
        prompts = [_clean(p) for p in prompts]
        for p in prompts:
            if len(p) > MAX_PROMPT_CHARS:
                raise ValueError(f"prompt of {len(p)} characters refused: at most "
                                 f"{MAX_PROMPT_CHARS} (task at most {keys.MAX_TASK_CHARS})")
        found = {p: self._lookup(p) for p in dict.fromkeys(prompts)}
        missing = [p for p, e in found.items() if e is None]
        if missing:
            for p, e in zip(missing, self._run_encoder(missing)):
                self._store(p, e)
                found[p] = e
        return [found[p] for p in prompts]

    def __call__(self, prompts: str | list[str]) -> torch.Tensor:
        """(B, max_length, dim) float32 on ``self.device``; padding positions are zero."""
        prompts = [prompts] if isinstance(prompts, str) else list(prompts)
        out = torch.zeros(len(prompts), self.cfg.max_length, self.cfg.dim)
        for i, e in enumerate(self.token_embeddings(prompts)):
            out[i, : e.shape[0]] = e
        return out.to(self.device)

    encode = __call__

    def release(self) -> None:
        """Drop the encoder (the cache keeps serving known prompts; a new one reloads it)."""
        if self._encoder is not None:
            self._id = self.encoder_id  # keep the identity: it may hash the weights
            self._encoder = None
            if torch.cuda.is_available():
                torch.cuda.empty_cache()
