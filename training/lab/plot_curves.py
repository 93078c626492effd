#!/usr/bin/python3
"""Overlays the loss curves of several runs (one per variant) in one PNG.

Usage: /usr/bin/python3 training/lab/plot_curves.py runs/full runs/no_memory ... --out docs/training_loss.png
Each run directory must hold loss.csv (written by train.py); the label is
the directory name.
"""

import argparse
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))  # training/
from lamem_train import curves  # noqa: E402


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("runs", nargs="+")
    ap.add_argument("--out", required=True)
    ap.add_argument("--title", default="training loss (diffusion eps-MSE), same data and budget")
    args = ap.parse_args()
    runs = []
    for r in args.runs:
        p = os.path.join(r, "loss.csv")
        if not os.path.exists(p):
            sys.exit(f"plot_curves.py: {p} not found")
        runs.append((os.path.basename(os.path.normpath(r)), curves.read_csv(p)))
    curves.plot(runs, args.out, args.title)
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
