"""Training variants (paper Tables 3 and 4), all trained on the same data
and budget:

  full           both vaults, memory tokens woven into the VLM sequence (eq. 9)
  no_short       w/o short-term memory: memory.use_short = false
  no_long        w/o long-term memory:  memory.use_long = false
  no_memory      w/o dual memory: both false (the memory-free baseline)
  policy_side    Table 4: condensed memory tokens go to the action expert, not the VLM
  raw_retrieval  Table 4: retrieved units, uncondensed, go to the action expert

The config of each carries memory.consumer, which the C++ engine reads to
run all six (docs/MODEL.md): the ablation's name for the last two (they
also need lamem_ref/ablations.py for training); for the first four the
config's own woven consumer, "weaver" (M_short / M_long of eq. 8 in S_t,
the default) or "weaver_raw" (the retrieved units of eq. 7 themselves in
S_t, no condenser).
"""

import copy

from lamem_ref.config import _ns

VARIANTS = {
    "full": (True, True, None),
    "no_short": (False, True, None),
    "no_long": (True, False, None),
    "no_memory": (False, False, None),
    "policy_side": (True, True, "policy_side"),
    "raw_retrieval": (True, True, "raw_retrieval"),
}

WOVEN = ("weaver", "weaver_raw")  # consumers a config may name: the memory in S_t


def raw_memory(cfg):
    """True when the memory read hands the retrieved units on uncondensed
    (memory.consumer raw_retrieval or weaver_raw; no condenser)."""
    return getattr(cfg.memory, "consumer", "weaver") in ("raw_retrieval", "weaver_raw")


def apply_variant(cfg, name):
    """Returns (config namespace with the variant's memory switches, ablation
    mode or None). cfg is not modified."""
    if name not in VARIANTS:
        raise ValueError(f"unknown variant {name!r} (known: {', '.join(VARIANTS)})")
    use_short, use_long, mode = VARIANTS[name]
    woven = cfg.raw["memory"].get("consumer", "weaver")
    if woven not in WOVEN:
        raise ValueError(f"config memory.consumer must be one of {', '.join(WOVEN)}, got {woven!r} "
                         "(the Table-4 consumers are variants: --variant policy_side / raw_retrieval)")
    raw = copy.deepcopy(cfg.raw)
    raw["memory"]["use_short"] = use_short
    raw["memory"]["use_long"] = use_long
    raw["memory"]["consumer"] = mode or woven
    out = _ns(raw)
    out.raw = raw
    return out, mode
