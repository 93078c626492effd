#!/usr/bin/python3
"""Trains the tiny SentencePiece tokenizer (LLaMA conventions: unk 0, BOS 1,
EOS 2, byte fallback, identity normalisation so "\\n" survives) on a
generated corpus of robot instructions wrapped in the prompt template.

Usage: /usr/bin/python3 training/make_tokenizer.py [--out checkpoints/tiny-untrained/tokenizer.model]
Deterministic: the corpus comes from a seeded generator and spm_train runs
single-threaded.
"""

import argparse
import os
import random
import shutil
import subprocess
import tempfile

VERBS = ["pick up", "put", "place", "move", "push", "open", "close", "stack", "lift", "wipe", "turn on",
         "turn off", "flip", "slide", "knock over", "drop", "grasp", "sweep", "pour", "rotate"]
COLORS = ["red", "green", "blue", "yellow", "orange", "purple", "black", "white", "pink", "brown"]
OBJECTS = ["block", "cube", "cup", "bowl", "spoon", "carrot", "eggplant", "towel", "plate", "can", "bottle",
           "drawer", "lid", "sponge", "marker", "banana", "apple", "pot", "pan", "basket", "mug", "book",
           "microwave", "cabinet", "faucet", "knife", "fork", "box", "jar", "cloth"]
PLACES = ["on the towel", "on the plate", "in the basket", "in the bowl", "on the table", "in the sink",
          "on top of the {c} {o}", "next to the {c} {o}", "into the drawer", "to the left", "to the right",
          "in the pot", "on the shelf", "behind the {o}", "in front of the {o}"]


def instruction(rng):
    v, c, o = rng.choice(VERBS), rng.choice(COLORS), rng.choice(OBJECTS)
    s = f"{v} the {c} {o}" if rng.random() < 0.7 else f"{v} the {o}"
    if rng.random() < 0.6:
        s += " " + rng.choice(PLACES).format(c=rng.choice(COLORS), o=rng.choice(OBJECTS))
    if rng.random() < 0.15:
        s += f" {rng.randint(1, 9)} times"
    return s


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--out", default="checkpoints/tiny-untrained/tokenizer.model")
    ap.add_argument("--vocab", type=int, default=1000)
    args = ap.parse_args()
    rng = random.Random(1234)
    with tempfile.TemporaryDirectory() as d:
        corpus = os.path.join(d, "corpus.txt")
        with open(corpus, "w") as f:
            for _ in range(20000):
                f.write(f"In: What action should the robot take to {instruction(rng)}?\n")
                f.write("Out:\n")
        prefix = os.path.join(d, "sp")
        subprocess.run(["spm_train", f"--input={corpus}", f"--model_prefix={prefix}", f"--vocab_size={args.vocab}",
                        "--model_type=bpe", "--character_coverage=1.0", "--byte_fallback=true",
                        "--normalization_rule_name=identity", "--unk_id=0", "--bos_id=1", "--eos_id=2",
                        "--pad_id=-1", "--hard_vocab_limit=false", "--num_threads=1", "--split_digits=true",
                        "--minloglevel=2"], check=True)
        os.makedirs(os.path.dirname(args.out) or ".", exist_ok=True)
        shutil.copy(prefix + ".model", args.out)
    print("wrote", args.out)


if __name__ == "__main__":
    main()
