#!/usr/bin/python3
"""Graft one part of a checkpoint onto another: a new checkpoint directory
that is --into's (config, statistics, tokenizer, every other tensor) with
the tensors of --part taken from --from.

Why: a part retrained alone on a frozen rest (train_policy.py --train-only
action_expert from the default) fits a model whose other parts still give
what that rest gave; the memory stage keeps the default's action expert
frozen and distils its control toward the default's, so the retrained
action expert can be measured on it without another memory stage. Both
checkpoints must have the same part shapes and the same normalisation
(dataset_statistics.json), or the graft is refused.

Usage: /usr/bin/python3 training/lab/graft.py --into runs/m39_rest/checkpoint \\
           --from runs/p2_dit/checkpoint --part action_expert --out runs/m39_p2/checkpoint
"""

import argparse
import filecmp
import json
import os
import shutil
import struct
import sys

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))  # training/
from lamem_ref.safetensors_io import load_file, save_file  # noqa: E402


def header(path):
    with open(path, "rb") as f:
        (n,) = struct.unpack("<Q", f.read(8))
        return json.loads(f.read(n))


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--into", required=True, help="the checkpoint that keeps everything but --part")
    ap.add_argument("--from", dest="source", required=True, help="the checkpoint whose --part is taken")
    ap.add_argument("--part", required=True, help="tensor name prefix, e.g. action_expert")
    ap.add_argument("--out", required=True, help="new checkpoint directory")
    args = ap.parse_args()
    prefix = args.part.rstrip(".") + "."
    into_w, from_w = (os.path.join(d, "model.safetensors") for d in (args.into, args.source))
    stats = [os.path.join(d, "dataset_statistics.json") for d in (args.into, args.source)]
    if not filecmp.cmp(*stats, shallow=False):
        sys.exit(f"graft.py: {stats[0]} and {stats[1]} differ: the part would see another normalisation")
    hi, hf = header(into_w), header(from_w)
    dtype = {e["dtype"] for k, e in hi.items() if k != "__metadata__"}
    if len(dtype) != 1:
        sys.exit(f"graft.py: {into_w} mixes dtypes {sorted(dtype)}")
    mine = {k for k in hi if k.startswith(prefix)}
    theirs = {k for k in hf if k.startswith(prefix)}
    if not mine or mine != theirs:
        sys.exit(f"graft.py: --part {args.part}: {len(mine)} tensors in --into, {len(theirs)} in --from, "
                 f"{len(mine ^ theirs)} in one only")
    bad = [k for k in mine if hi[k]["shape"] != hf[k]["shape"]]
    if bad:
        sys.exit(f"graft.py: {bad[0]}: shape {hi[bad[0]]['shape']} against {hf[bad[0]]['shape']}")
    weights = load_file(into_w)
    donor = load_file(from_w)
    weights.update({k: donor[k] for k in mine})
    os.makedirs(args.out, exist_ok=True)
    for name in ("config.json", "dataset_statistics.json", "tokenizer.model"):
        shutil.copyfile(os.path.join(args.into, name), os.path.join(args.out, name))
    meta = dict(hi.get("__metadata__", {}), grafted=f"{args.part} from {args.source}")
    save_file(weights, os.path.join(args.out, "model.safetensors"), dtype.pop(), meta)
    print(f"graft.py: {args.out}: {len(mine)} {args.part} tensors from {args.source}, "
          f"{len(weights) - len(mine)} from {args.into}")


if __name__ == "__main__":
    main()
