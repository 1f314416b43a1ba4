"""Prompt encoder: tiny UMT5 + word-hash tokenizer, Wan-style padding, on-disk cache."""

from __future__ import annotations

import os

import pytest
import torch

from dtwm_data import keys
from dtwm_model.network.pipeline_config import TextConfig
from dtwm_model.network.text import PromptEncoder, WordHashTokenizer


def tiny_cfg(**kw) -> TextConfig:
    base = dict(kind="tiny", max_length=16, dim=32, vocab_size=512, num_layers=1, num_heads=2,
                d_kv=8, d_ff=32, dtype="float32")
    base.update(kw)
    return TextConfig(**base)


def test_word_hash_tokenizer_is_deterministic_and_padded():
    tok = WordHashTokenizer(512)
    a = tok(["Pick up the cup", "pick UP  the cup!"], max_length=8)
    assert torch.equal(a["input_ids"][0], a["input_ids"][1])  # case/punctuation-insensitive
    ids = a["input_ids"][0].tolist()
    assert ids[4] == tok.eos_token_id and ids[5:] == [0, 0, 0]
    assert all(2 <= i < 512 for i in ids[:4])
    assert a["attention_mask"][0].tolist() == [1] * 5 + [0] * 3


def test_embeddings_shape_padding_and_cache(tmp_path):
    enc = PromptEncoder(tiny_cfg(), cache_dir=tmp_path)
    prompts = [keys.instruction_for_task("pour_water"), keys.NEGATIVE_PROMPT]
    out = enc(prompts)
    assert out.shape == (2, 16, 32)
    n_neg = 2 + 1  # "bad detailed" + eos
    assert out[1, n_neg:].abs().sum() == 0 and out[1, :n_neg].abs().sum() > 0
    assert enc.encoder_calls == 2
    enc(prompts[::-1])  # memory hit
    assert enc.encoder_calls == 2
    # a fresh encoder reads the disk cache and never builds the model
    fresh = PromptEncoder(tiny_cfg(), cache_dir=tmp_path)
    torch.testing.assert_close(fresh(prompts), out, rtol=0, atol=0)
    assert fresh.encoder_calls == 0
    files = list(tmp_path.rglob("*.safetensors"))
    assert len(files) == 2


def test_cache_is_keyed_by_encoder(tmp_path):
    a = PromptEncoder(tiny_cfg(seed=0), cache_dir=tmp_path)
    b = PromptEncoder(tiny_cfg(seed=1), cache_dir=tmp_path)
    assert a.encoder_id != b.encoder_id
    assert not torch.allclose(a("bad detailed"), b("bad detailed"))


def test_umt5_folder_path(tmp_path):
    """The umt5 code path on a tiny UMT5 saved in transformers format with a fast tokenizer."""
    from tokenizers import Tokenizer, models, pre_tokenizers
    from transformers import PreTrainedTokenizerFast

    from dtwm_model.network.text import build_tiny_umt5

    cfg = tiny_cfg()
    build_tiny_umt5(cfg).save_pretrained(tmp_path / "text_encoder")
    vocab = {"<pad>": 0, "</s>": 1, "<unk>": 2, "bad": 3, "detailed": 4}
    core = Tokenizer(models.WordLevel(vocab, unk_token="<unk>"))
    core.pre_tokenizer = pre_tokenizers.Whitespace()
    fast = PreTrainedTokenizerFast(tokenizer_object=core, pad_token="<pad>", eos_token="</s>",
                                   unk_token="<unk>")
    fast.save_pretrained(tmp_path / "tokenizer")
    umt5 = TextConfig(kind="umt5", encoder_path=str(tmp_path / "text_encoder"), max_length=16, dim=32,
                      dtype="float32")
    out = PromptEncoder(umt5, cache_dir=tmp_path / "cache")("bad detailed")
    assert out.shape == (1, 16, 32)
    assert out[0, :2].abs().sum() > 0 and out[0, 2:].abs().sum() == 0


def test_missing_umt5_folder_names_it(tmp_path):
    cfg = TextConfig(kind="umt5", encoder_path=str(tmp_path / "nope"))
    with pytest.raises(FileNotFoundError, match="nope.*encoder_path"):
        PromptEncoder(cfg, cache_dir=tmp_path)("bad detailed")


# ------------------------------------------------------------------ bounds and faults (#14)
def test_memory_cache_is_an_lru_of_bounded_size(tmp_path):
    enc = PromptEncoder(tiny_cfg(), use_disk_cache=False, memory_entries=2)
    enc(["alpha"]), enc(["beta"]), enc(["alpha"]), enc(["gamma"])  # beta is least recent
    assert list(enc._memory) == ["alpha", "gamma"] and enc.encoder_calls == 3
    enc(["alpha"])
    assert enc.encoder_calls == 3
    enc(["beta"])
    assert enc.encoder_calls == 4 and len(enc._memory) == 2


def test_disk_cache_is_capped_least_recently_used_first(tmp_path):
    enc = PromptEncoder(tiny_cfg(), cache_dir=tmp_path)
    enc(["one"])
    size = next(tmp_path.rglob("*.safetensors")).stat().st_size
    enc = PromptEncoder(tiny_cfg(), cache_dir=tmp_path, disk_bytes=int(2.5 * size))
    for i, word in enumerate(["two", "three", "four", "five"]):
        enc([word])
        for k, f in enumerate(sorted(tmp_path.rglob("*.safetensors"), key=lambda f: f.stat().st_mtime)):
            os.utime(f, (1e9 + k, 1e9 + k))  # mtimes in write order, whatever the clock resolution
    files = list(tmp_path.rglob("*.safetensors"))
    assert sum(f.stat().st_size for f in files) <= 2.5 * size and len(files) == 2
    fresh = PromptEncoder(tiny_cfg(), cache_dir=tmp_path)
    fresh(["four", "five"])
    assert fresh.encoder_calls == 0  # the two most recent survived


def test_unwritable_cache_falls_back_to_memory(tmp_path, caplog):
    blocker = tmp_path / "not_a_dir"
    blocker.write_text("")
    enc = PromptEncoder(tiny_cfg(), cache_dir=blocker / "cache")  # mkdir fails: NotADirectory
    out = enc(["pick up the cup"])
    assert out.shape == (1, 16, 32) and enc.disk_error and "memory only" in enc.disk_error
    assert "not writable" in caplog.text
    enc(["pick up the cup"]), enc(["another task"])
    assert enc.encoder_calls == 2


def test_unreadable_cache_file_is_a_miss(tmp_path):
    enc = PromptEncoder(tiny_cfg(), cache_dir=tmp_path)
    ref = enc(["pour water"])
    (f,) = tmp_path.rglob("*.safetensors")
    f.write_bytes(f.read_bytes()[:20])  # truncated
    fresh = PromptEncoder(tiny_cfg(), cache_dir=tmp_path)
    torch.testing.assert_close(fresh(["pour water"]), ref)
    assert fresh.encoder_calls == 1


def test_over_long_prompt_is_refused():
    from dtwm_model.network.text import MAX_PROMPT_CHARS

    enc = PromptEncoder(tiny_cfg(), use_disk_cache=False)
    with pytest.raises(ValueError, match=f"at most {MAX_PROMPT_CHARS}"):
        enc(["word " * MAX_PROMPT_CHARS])
    assert enc.encoder_calls == 0
    assert enc([keys.instruction_for_task("x" * keys.MAX_TASK_CHARS)]).shape == (1, 16, 32)


def test_unwritable_dtwm_cache_env_still_encodes(tmp_path, monkeypatch):
    """The issue's set-up: ``DTWM_CACHE`` points somewhere that cannot be created."""
    blocker = tmp_path / "file"
    blocker.write_text("")
    monkeypatch.setenv("DTWM_CACHE", str(blocker / "cache"))
    enc = PromptEncoder(tiny_cfg())
    assert enc([keys.instruction_for_task("pour_water")]).shape == (1, 16, 32)
    assert enc.disk_error and str(blocker) in enc.disk_error


def test_a_restored_encoder_is_built_at_the_first_miss_and_again_after_release(tmp_path):
    """``encoder_factory`` + ``weights`` (a checkpoint's tiny encoder): the identity comes from
    the weights, equal to that of the encoder built at once; the factory runs only on a miss,
    and again after ``release``, so the checkpoint's weights (not the seed's) serve every miss."""
    from dtwm_model.network.text import build_tiny_umt5

    trained = build_tiny_umt5(tiny_cfg(seed=5)).state_dict()  # not what seed 0 builds
    built = []

    def factory():
        built.append(1)
        enc = build_tiny_umt5(tiny_cfg())
        enc.load_state_dict(trained)
        return enc

    eager = build_tiny_umt5(tiny_cfg())
    eager.load_state_dict(trained)
    reference = PromptEncoder(tiny_cfg(), encoder=eager, cache_dir=tmp_path / "a")
    lazy = PromptEncoder(tiny_cfg(), cache_dir=tmp_path / "b", encoder_factory=factory, weights=trained)
    assert lazy.encoder_id == reference.encoder_id and built == []
    first = lazy("pick up the cup")
    assert built == [1]
    torch.testing.assert_close(first, reference("pick up the cup"), rtol=0, atol=0)
    lazy.release()
    torch.testing.assert_close(lazy.encode("pour the water"), reference("pour the water"), rtol=0, atol=0)
    assert built == [1, 1] and lazy.encoder_id == reference.encoder_id
