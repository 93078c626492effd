#!/usr/bin/python3
"""Copies a checkpoint with its memory gates (memory.gate "tanh") rescaled:
every llm.layers.N.self_attn.memory_gate g becomes atanh(scale * tanh g), so
--scale 0 shuts the memory out (the per-frame policy the stage started
from, if the rest of the LLM did not move) and --scale 1 copies it as is.
A probe: does a checkpoint's control depend on how far its gates are open?

  /usr/bin/python3 training/lab/set_gates.py runs/m31_answer/checkpoint --scale 0 --out /tmp/shut
"""

import argparse
import json
import os
import shutil
import struct
import sys

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))  # training/

import torch  # noqa: E402

from lamem_ref.safetensors_io import load_file, save_file  # noqa: E402


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("checkpoint")
    ap.add_argument("--scale", type=float, required=True, help="factor on every tanh(g), in [0, 1]")
    ap.add_argument("--out", required=True, help="new checkpoint directory (must not exist)")
    args = ap.parse_args()
    if not 0.0 <= args.scale <= 1.0:
        sys.exit("set_gates.py: --scale must be in [0, 1]")
    if os.path.exists(args.out):
        sys.exit(f"set_gates.py: {args.out} exists")
    path = os.path.join(args.checkpoint, "model.safetensors")
    with open(path, "rb") as f:  # the header: the file's dtype and metadata, which load_file does not return
        header = json.loads(f.read(struct.unpack("<Q", f.read(8))[0]))
    meta = header.pop("__metadata__", None)
    tensors = load_file(path)
    gates = [k for k in tensors if k.endswith(".memory_gate")]
    if not gates:
        sys.exit(f"set_gates.py: {args.checkpoint} has no memory gates (memory.gate is not tanh)")
    shutil.copytree(args.checkpoint, args.out)
    dtype = header[gates[0]]["dtype"]
    for k in gates:
        t = torch.tanh(tensors[k].float()) * args.scale
        tensors[k] = torch.atanh(t.clamp(-1 + 1e-3, 1 - 1e-3))
    save_file(tensors, os.path.join(args.out, "model.safetensors"), dtype, meta)
    print(f"set_gates.py: {len(gates)} gate tensors scaled by {args.scale} -> {args.out}")


if __name__ == "__main__":
    main()
