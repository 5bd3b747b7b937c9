"""A randomly initialised CLIP folder written locally (no download), for tests and latency benchmarks.

The tokenizer has a byte-level vocabulary without merges (one token per character), so its sequences are
longer than real CLIP's: an upper bound on text-encoder cost.
"""

from __future__ import annotations

import json
from pathlib import Path

SPECIAL_TOKENS = ("<|startoftext|>", "<|endoftext|>")


def byte_symbols() -> list[str]:
    """The 256 printable stand-ins GPT-2/CLIP byte-level BPE uses for bytes."""
    printable = list(range(ord("!"), ord("~") + 1)) + list(range(ord("¡"), ord("¬") + 1)) \
        + list(range(ord("®"), ord("ÿ") + 1))
    symbols, extra = [], 0
    for b in range(256):
        if b in printable:
            symbols.append(chr(b))
        else:
            symbols.append(chr(256 + extra))
            extra += 1
    return symbols


def write_random_clip(path: str | Path, size: str = "tiny", seed: int = 0) -> Path:
    """size 'tiny' (fast, for tests) or 'vit-b32' (ViT-B/32 shapes, for latency); projection is 512 either way."""
    import torch
    from transformers import CLIPConfig, CLIPModel, CLIPTokenizer

    path = Path(path)
    path.mkdir(parents=True, exist_ok=True)
    symbols = byte_symbols()
    vocab = {token: i for i, token in enumerate([*symbols, *(s + "</w>" for s in symbols), *SPECIAL_TOKENS])}
    (path / "vocab.json").write_text(json.dumps(vocab))
    (path / "merges.txt").write_text("#version: 0.2\n")
    tokenizer = CLIPTokenizer(str(path / "vocab.json"), str(path / "merges.txt"))
    if size == "tiny":
        text = {"hidden_size": 32, "intermediate_size": 64, "num_hidden_layers": 1, "num_attention_heads": 2}
        vision = {"hidden_size": 32, "intermediate_size": 64, "num_hidden_layers": 1, "num_attention_heads": 2,
                  "image_size": 64, "patch_size": 16}
    elif size == "vit-b32":
        text, vision = {}, {"patch_size": 32}
    else:
        raise ValueError(f"size must be 'tiny' or 'vit-b32', got {size!r}")
    start, end = (vocab[t] for t in SPECIAL_TOKENS)
    text = {**text, "vocab_size": len(vocab), "bos_token_id": start, "eos_token_id": end, "pad_token_id": end}
    config = CLIPConfig(text_config=text, vision_config=vision, projection_dim=512)
    torch.manual_seed(seed)
    CLIPModel(config).save_pretrained(path)
    tokenizer.save_pretrained(path)
    return path
