"""Reads the model config JSON (schema in common/model/config.h)."""

import json
from types import SimpleNamespace


def _ns(d):
    if isinstance(d, dict):
        return SimpleNamespace(**{k: _ns(v) for k, v in d.items()})
    if isinstance(d, list):
        return [_ns(v) for v in d]
    return d


def load_config(path):
    with open(path) as f:
        raw = json.load(f)
    cfg = _ns(raw)
    cfg.raw = raw
    return cfg


def grid_size(cfg):
    return cfg.image_size // cfg.vision[0].patch


def num_memory_tokens(cfg):
    m = cfg.memory
    return (m.n_short_latents if m.use_short else 0) + (m.n_long_latents if m.use_long else 0)


def memory_gated(cfg):
    """memory.gate "tanh": the memory enters the LLM through zero-initialised
    per-head gates (llm.py) instead of as rows of S_t; "none" (the default)."""
    g = getattr(cfg.memory, "gate", "none")
    if g not in ("none", "tanh"):
        raise ValueError(f'memory.gate must be "none" or "tanh", not {g!r}')
    return g == "tanh"


DELTA_NAMES = ["dx", "dy", "dz", "droll", "dpitch", "dyaw", "gripper"]


def state_names(cfg):
    """The proprioceptive vector the checkpoint reads ("state": {names, units});
    [] when it declares none (no state token)."""
    st = cfg.raw.get("state") or {}
    return list(st.get("names", []))


def state_dim(cfg):
    return len(state_names(cfg))


def action_representation(cfg):
    """"delta" (the default when "action_space" is absent) or "absolute"."""
    return (cfg.raw.get("action_space") or {}).get("representation", "delta")
