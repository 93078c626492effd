"""Writes a trained model as a checkpoint directory (docs/MODEL.md
"Checkpoint directory") with the existing writer
(lamem_ref.safetensors_io.save_file):

  config.json               the variant's config, name "<config>-<variant>",
                            note = what it was trained on and for how long
  model.safetensors         state_dict in F32 / F16 / BF16
  tokenizer.model           copied
  dataset_statistics.json   from the training data

The two Table-4 ablations (policy_side, raw_retrieval) have weights the C++
engine does not know (policy_memory.*) and a different dataflow, so their
directory gets config.pytorch.json instead of config.json: the C++ loader
then refuses it with a clear "missing config.json" error instead of silently
running it as the full model.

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
    cfg_name = "config.json" if mode is None else "config.pytorch.json"
    stale = os.path.join(out_dir, "config.pytorch.json" if mode is None else "config.json")
    if os.path.exists(stale):
        os.remove(stale)
    with open(os.path.join(out_dir, cfg_name), "w") as f:
        json.dump(raw, f, indent=2)
    save_file(model.state_dict(), os.path.join(out_dir, "model.safetensors"), dtype=dtype,
              metadata=dict(metadata, name=raw["name"], variant=variant))
    tok_out = os.path.join(out_dir, "tokenizer.model")
    if os.path.abspath(tokenizer) != os.path.abspath(tok_out):
        shutil.copy(tokenizer, tok_out)
    with open(os.path.join(out_dir, "dataset_statistics.json"), "w") as f:
        json.dump(stats, f, indent=2)
    return os.path.join(out_dir, cfg_name)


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
