"""Training variants (paper Tables 3 and 4), all trained on the same data
and budget:

  full           both vaults, memory tokens woven into the VLM sequence (eq. 9)
  no_short       w/o short-term memory: memory.use_short = false
  no_long        w/o long-term memory:  memory.use_long = false
  no_memory      w/o dual memory: both false (the memory-free baseline)
  policy_side    Table 4: condensed memory tokens go to the action expert, not the VLM
  raw_retrieval  Table 4: retrieved units, uncondensed, go to the action expert

The config of each carries memory.consumer ("weaver", or the ablation's
name), which the C++ engine reads to run all six (docs/MODEL.md); the last
two also need lamem_ref/ablations.py for training.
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


def apply_variant(cfg, name):
    """Returns (config namespace with the variant's memory switches, ablation
    mode or None). cfg is not modified."""
    if name not in VARIANTS:
        raise ValueError(f"unknown variant {name!r} (known: {', '.join(VARIANTS)})")
    use_short, use_long, mode = VARIANTS[name]
    raw = copy.deepcopy(cfg.raw)
    raw["memory"]["use_short"] = use_short
    raw["memory"]["use_long"] = use_long
    raw["memory"]["consumer"] = mode or "weaver"
    out = _ns(raw)
    out.raw = raw
    return out, mode
