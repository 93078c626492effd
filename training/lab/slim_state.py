#!/usr/bin/python3
"""Writes a small copy of a pretrain.py or train.py state for --init only.

A run's state.pt holds the optimizer's moments (twice the parameters) and
the model in float32, so it is several times the size worth keeping when the
next stage only starts from it (`--init` reads the model and the training-only
heads, never the optimizer). This drops `opt`, casts every floating tensor of
the model and the heads to bfloat16 (or --dtype float16 / float32), and keeps
the rest (args, iteration, reports) as it is. `--init` copies the values into
float32 parameters, so a slim state starts the next stage from the run's
weights rounded to 8 bits of mantissa. It cannot be --resume'd.

Usage: /usr/bin/python3 training/lab/slim_state.py runs/perception/state.pt training/bases/perception/state.pt
"""

import argparse
import os
import sys

import torch

DTYPES = {"bfloat16": torch.bfloat16, "float16": torch.float16, "float32": torch.float32}


def cast(obj, dtype):
    """obj with every floating tensor inside (nested dicts and lists) cast to dtype."""
    if torch.is_tensor(obj):
        return obj.to(dtype) if obj.is_floating_point() else obj
    if isinstance(obj, dict):
        return {k: cast(v, dtype) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return type(obj)(cast(v, dtype) for v in obj)
    return obj


def slim(state, dtype=torch.bfloat16):
    """-> the state without its optimizer, weights cast; marked slim."""
    if not isinstance(state, dict) or "model" not in state:
        raise ValueError("not a pretrain.py / train.py state (no 'model')")
    out = {k: v for k, v in state.items() if k not in ("opt", "model")}
    out["model"] = cast(state["model"], dtype)
    for k, v in state.items():  # the training-only heads: whatever else holds tensors
        if k not in ("opt", "model", "args", "rows", "reports", "stats") and isinstance(v, dict):
            out[k] = cast(v, dtype)
    out["slim"] = str(dtype).replace("torch.", "")
    return out


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("src")
    ap.add_argument("dst")
    ap.add_argument("--dtype", default="bfloat16", choices=sorted(DTYPES))
    a = ap.parse_args()
    try:
        state = torch.load(a.src)
        out = slim(state, DTYPES[a.dtype])
    except (OSError, RuntimeError, ValueError) as e:
        sys.exit(f"slim_state.py: {a.src}: {e}")
    os.makedirs(os.path.dirname(os.path.abspath(a.dst)), exist_ok=True)
    torch.save(out, a.dst + ".tmp")
    os.replace(a.dst + ".tmp", a.dst)
    print(f"{a.src} ({os.path.getsize(a.src) / 1e6:.1f} MB) -> {a.dst} ({os.path.getsize(a.dst) / 1e6:.1f} MB, {a.dtype})")


if __name__ == "__main__":
    main()
