#!/usr/bin/python3
"""Re-exports a training run's checkpoint from its state.pt with the current
export code (lamem_train/export.py), as train.py does at the end of a run,
without the training data:

  /usr/bin/python3 training/lab/export_run.py runs/policy_side [--out DIR] [--dtype F16]

Writes <run>/checkpoint/ (or --out): config.json (memory.consumer set, so
the C++ engine runs every variant), model.safetensors (the run's
--export-dtype unless --dtype), tokenizer.model, dataset_statistics.json
(the statistics the run trained with). The half-precision probe uses a
seeded synthetic input (train.py uses the first training step); its result
is printed and, for the default --out, stored in <run>/run.json "export".

A pretrain.py run with --diffusion-weight (stage 1c: towers, projector, LLM,
weaver and action expert trained per frame) exports as the no_memory
variant, the one model it trains whole; its statistics are the state's, or
for runs that did not store them the data directory's
dataset_statistics.json (what pretrain.py normalised with).

Use it for runs trained before an export change (e.g. the Table-4 ablations,
once exported as config.pytorch.json). `train.py --resume` on a run that has
reached its budget does the same with the data at hand.
"""

import os
import sys

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))  # training/
from lamem_train import runtime_env  # noqa: E402

if __name__ == "__main__":
    runtime_env.ensure()

import argparse  # noqa: E402
import json  # noqa: E402

import torch  # noqa: E402

from lamem_ref.config import load_config  # noqa: E402
from lamem_ref.tokenizer import PromptTokenizer  # noqa: E402
from lamem_train import curves, export  # noqa: E402
from lamem_train.data import load_statistics  # noqa: E402
from lamem_train.build_model import build  # noqa: E402
from lamem_train.variants import apply_variant  # noqa: E402

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))


def resolve(path):
    """A path stored in state.pt: as given, else relative to the repo root."""
    if os.path.exists(path) or os.path.isabs(path):
        return path
    return os.path.join(ROOT, path)


def reexport(run_dir, out=None, dtype=None):
    """-> (checkpoint dir, probe error)."""
    state = torch.load(os.path.join(run_dir, "state.pt"))
    a = state["args"]
    it, elapsed, rows = state["iteration"], state["elapsed_s"], state["rows"]
    if not it:
        raise ValueError(f"{run_dir}: state.pt has 0 iterations: nothing to export")
    ema = curves.ema([r[2] for r in rows])[-1] if rows else float("nan")
    per_frame = "variant" not in a  # a pretrain.py state
    if per_frame:
        if a.get("target") != "vlm" or not a.get("diffusion_weight"):
            raise ValueError(f"{run_dir}: a pretrain.py state without the action expert (needs --target vlm "
                             "--diffusion-weight): nothing to export")
        variant = "no_memory"
        stats = state.get("stats") or load_statistics(os.path.join(resolve(a["data"]), "dataset_statistics.json"))
        note = (f"TRAINED variant no_memory per frame (pretrain.py stage 1c): {it} iterations of {a['batch']} "
                f"frames, {elapsed / 60:.1f} min on CPU, on {a['data']}; final loss EMA {ema:.4f}; from "
                f"{a['init'] or 'scratch'} (exported by export_run.py)")
    else:
        variant, stats = a["variant"], state["stats"]
        note = (f"TRAINED variant {a['variant']}: {it} iterations (W={a['window']}, B={a['streams']}, "
                f"R={a['repeats']}), {elapsed / 60:.1f} min on CPU, on {a['data']}; final loss EMA {ema:.4f} "
                f"(re-exported from state.pt by export_run.py)")
    cfg, mode = apply_variant(load_config(resolve(a["config"])), variant)
    model = build(cfg, mode, a["seed"])
    if per_frame:
        need = [k for k in model.state_dict() if k.startswith(("vision.", "projector.", "llm.", "weaver.",
                                                               "action_expert."))]
        missing = [k for k in need if k not in state["model"]]
        if missing:
            raise ValueError(f"{run_dir}: state.pt lacks {missing[0]}")
        model.load_state_dict(state["model"], strict=False)
    else:  # a run with --ema exports its average, as train.py does
        model.load_state_dict(dict(state["model"], **(state.get("ema") or {})))
    model.eval()
    ckpt = out or os.path.join(run_dir, "checkpoint")
    dtype = dtype or a.get("export_dtype", "F16")
    tokenizer = resolve(a["tokenizer"])
    export.export(model, cfg, mode, variant, ckpt, tokenizer, stats, dtype, note,
                  dict(iterations=it, data=a["data"]))
    loaded = export.check_roundtrip(model, os.path.join(ckpt, "model.safetensors"))
    g = torch.Generator().manual_seed(0)
    image = torch.randint(0, 256, (cfg.image_size, cfg.image_size, 3), generator=g, dtype=torch.uint8)
    chunk = torch.randn(cfg.action_expert.horizon, cfg.action_expert.action_dim, generator=g).clamp(-1, 1)
    ids = PromptTokenizer(tokenizer, cfg.llm.max_instruction_tokens).encode("pick up the red block")
    probe = lambda m: m.action_expert(chunk, 50, m.weaver(m.llm, ids, m.projector(
        torch.cat([v(image) for v in m.vision], -1))))
    with torch.no_grad():
        err = export.half_precision_error(model, loaded, probe)
    return ckpt, dtype, err


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("run", help="run directory holding state.pt")
    ap.add_argument("--out", default="", help="checkpoint directory (default <run>/checkpoint)")
    ap.add_argument("--dtype", default="", choices=["", "F32", "F16", "BF16"])
    args = ap.parse_args()
    torch.set_num_threads(1)
    try:
        ckpt, dtype, err = reexport(args.run, args.out or None, args.dtype or None)
    except (OSError, ValueError, KeyError, RuntimeError) as e:
        sys.exit(f"export_run.py: {type(e).__name__}: {e}")
    run_json = os.path.join(args.run, "run.json")
    if not args.out and os.path.exists(run_json):
        with open(run_json) as f:
            run = json.load(f)
        run["export"] = dict(dir=ckpt, dtype=dtype, probe_max_abs_error=err, by="export_run.py")
        with open(run_json, "w") as f:
            json.dump(run, f, indent=2)
    print(f"export_run.py: exported {ckpt} ({dtype}; probe eps max |err| vs fp32 {err:.2e})")


if __name__ == "__main__":
    main()
