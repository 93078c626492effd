"""Writes a trained model as a checkpoint directory (docs/MODEL.md
"Checkpoint directory") with the existing writer
(lamem_ref.safetensors_io.save_file):

  config.json               the variant's config, name "<config>-<variant>",
                            note = what it was trained on and for how long
  model.safetensors         state_dict in F32 / F16 / BF16
  tokenizer.model           copied
  dataset_statistics.json   from the training data

Every variant gets config.json with memory.consumer set: the config's woven
consumer ("weaver" or "weaver_raw") for the four Table-3 variants,
"policy_side" / "raw_retrieval" for the Table-4 ablations, whose
policy_memory.* weights and dataflow (memory rows as extra DiT tokens,
lamem_ref/ablations.py) the C++ engine runs from that field
(docs/MODEL.md "Memory consumers"). A config.pytorch.json left in the
directory by an older export (when the C++ engine did not run the ablations)
is removed.

half_precision_error() measures what the F16/BF16 rounding does to the
output of the policy (parity check before committing a half checkpoint).
"""

import json
import os
import shutil

import torch

from lamem_ref.safetensors_io import load_file, save_file


def export(model, cfg, mode, variant, out_dir, tokenizer, stats, dtype, note, metadata):
    os.makedirs(out_dir, exist_ok=True)
    raw = dict(cfg.raw)
    raw["name"] = f"{cfg.raw['name']}-{variant}"
    raw["note"] = note
    raw["training_variant"] = variant
    raw["memory"] = dict(raw["memory"], consumer=mode or raw["memory"].get("consumer", "weaver"))
    stale = os.path.join(out_dir, "config.pytorch.json")
    if os.path.exists(stale):
        os.remove(stale)
    cfg_path = os.path.join(out_dir, "config.json")
    with open(cfg_path, "w") as f:
        json.dump(raw, f, indent=2)
    save_file(model.state_dict(), os.path.join(out_dir, "model.safetensors"), dtype=dtype,
              metadata=dict(metadata, name=raw["name"], variant=variant))
    tok_out = os.path.join(out_dir, "tokenizer.model")
    if os.path.abspath(tokenizer) != os.path.abspath(tok_out):
        shutil.copy(tokenizer, tok_out)
    with open(os.path.join(out_dir, "dataset_statistics.json"), "w") as f:
        json.dump(stats, f, indent=2)
    return cfg_path


def check_roundtrip(model, path):
    """The written file holds exactly the model's keys and shapes."""
    loaded = load_file(path)
    sd = model.state_dict()
    if set(loaded) != set(sd):
        raise RuntimeError(f"{path}: keys differ: missing {sorted(set(sd) - set(loaded))[:5]}, "
                           f"extra {sorted(set(loaded) - set(sd))[:5]}")
    for k, v in sd.items():
        if tuple(loaded[k].shape) != tuple(v.shape):
            raise RuntimeError(f"{path}: {k} shape {list(loaded[k].shape)} != {list(v.shape)}")
    return loaded


@torch.no_grad()
def half_precision_error(model, loaded, fn):
    """max |fn(model with the loaded (rounded) weights) - fn(model)|; fn
    takes the model and returns a tensor. The model is restored after."""
    ref = fn(model)
    orig = {k: v.clone() for k, v in model.state_dict().items()}
    model.load_state_dict(loaded)
    try:
        out = fn(model)
    finally:
        model.load_state_dict(orig)
    return float((out - ref).abs().max())
