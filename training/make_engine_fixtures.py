#!/usr/bin/python3
"""Writes the engine's golden fixtures (tests/fixtures/engine/): a micro
model (config.json, model.safetensors, tokenizer.model,
dataset_statistics.json) and golden inputs/outputs per module
(golden.safetensors + golden.json) computed by training/lamem_ref, so the
C++ parity tests run without torch.

Usage: /usr/bin/python3 training/make_engine_fixtures.py   (from the repo root)
"""

import json
import os
import shutil
import sys

import torch

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from lamem_ref import action_expert as ae  # noqa: E402
from lamem_ref.config import load_config  # noqa: E402
from lamem_ref.model import LaMemVLA, randomize_  # noqa: E402
from lamem_ref.prng import gaussian  # noqa: E402
from lamem_ref.safetensors_io import save_file  # noqa: E402
from lamem_ref.tokenizer import PromptTokenizer  # noqa: E402
from lamem_ref.vision import encode_image  # noqa: E402

OUT = "tests/fixtures/engine"
MICRO = {
    "name": "micro-fixture",
    "note": "untrained, seeded weights for parity tests only",
    "image_size": 56,
    "vision": [
        {"patch": 14, "width": 32, "depth": 3, "heads": 2, "mlp": 64, "class_token": True, "registers": 2,
         "layerscale": True, "mean": [0.485, 0.456, 0.406], "std": [0.229, 0.224, 0.225]},
        {"patch": 14, "width": 48, "depth": 3, "heads": 2, "mlp": 96, "class_token": False, "registers": 0,
         "layerscale": False, "mean": [0.5, 0.5, 0.5], "std": [0.5, 0.5, 0.5]},
    ],
    "llm": {"vocab": 818, "hidden": 64, "layers": 2, "heads": 2, "ffn": 160, "rope_theta": 10000.0,
            "rms_eps": 1e-5, "n_action_queries": 2, "max_instruction_tokens": 48},
    "memory": {"n_short_tokens": 4, "capacity": 4, "top_k": 2, "n_query_slots": 2, "n_short_latents": 3,
               "n_long_latents": 2, "heads": 2, "mlp_ratio": 2.0, "blocks": 1, "use_short": True, "use_long": True},
    "action_expert": {"hidden": 32, "depth": 2, "heads": 2, "horizon": 16, "action_dim": 7, "train_steps": 100,
                      "inference_steps": 10, "cfg_scale": 1.5},
}
STATS = {"fixture_dataset": {"action": {
    "q01": [-0.03, -0.04, -0.05, -0.1, -0.12, -0.2, 0.0],
    "q99": [0.03, 0.045, 0.05, 0.11, 0.1, 0.2, 1.0],
    "mask": [True, True, True, True, True, True, False]}}}
INSTRUCTIONS = ["pick up the red block", "Put The Spoon On The Towel", "open the drawer 3 times",
                "move the café mug to the left"]


@torch.no_grad()
def main():
    os.makedirs(OUT, exist_ok=True)
    with open(f"{OUT}/config.json", "w") as f:
        json.dump(MICRO, f, indent=2)
    with open(f"{OUT}/dataset_statistics.json", "w") as f:
        json.dump(STATS, f, indent=2)
    shutil.copy("checkpoints/tiny-untrained/tokenizer.model", f"{OUT}/tokenizer.model")
    cfg = load_config(f"{OUT}/config.json")
    model = LaMemVLA(cfg, with_memory=False)
    randomize_(model, seed=20240601)
    save_file(model.state_dict(), f"{OUT}/model.safetensors", metadata={"name": cfg.name})

    g = torch.Generator().manual_seed(7)
    gold, meta = {}, {}
    # Vision: a resized uint8 image -> per-backbone features -> X_t.
    img = torch.randint(0, 256, (cfg.image_size, cfg.image_size, 3), generator=g, dtype=torch.uint8)
    gold["image"] = img.to(torch.float32)
    for i, v in enumerate(model.vision):
        gold[f"vision.{i}.features"] = v(img)
    x_t = encode_image(model.vision, model.projector, img)
    gold["x_t"] = x_t
    # Tokenizer ids.
    tok = PromptTokenizer(f"{OUT}/tokenizer.model", cfg.llm.max_instruction_tokens)
    meta["instructions"] = [{"text": s, "ids": tok.encode(s)} for s in INSTRUCTIONS]
    ids = meta["instructions"][0]["ids"]
    # Weaver: S_t with both vaults, short only, none.
    c = cfg.llm.hidden
    m_s = torch.randn(cfg.memory.n_short_latents, c, generator=g)
    m_l = torch.randn(cfg.memory.n_long_latents, c, generator=g)
    gold["m_short"], gold["m_long"] = m_s, m_l
    gold["weaver.s_t"] = model.weaver.sequence(model.llm, ids, x_t, m_s, m_l)
    z = model.weaver(model.llm, ids, x_t, m_s, m_l)
    gold["z_action"] = z
    gold["z_action.short_only"] = model.weaver(model.llm, ids, x_t, m_s, None)
    gold["z_action.no_memory"] = model.weaver(model.llm, ids, x_t, None, None)
    # DiT: one forward at t = 50, conditional and null.
    dit = model.action_expert
    x = torch.randn(cfg.action_expert.horizon, cfg.action_expert.action_dim, generator=g)
    gold["dit.x"], gold["dit.z"] = x, z
    gold["dit.eps"] = dit(x, 50, z)
    gold["dit.eps_null"] = dit(x, 50, dit.z_embedder.uncondition)
    meta["dit_t"] = 50
    # Noise and DDIM samples.
    meta["noise_seed"] = 42
    gold["noise.seed42"] = torch.tensor(gaussian(42, 7 * 16), dtype=torch.float32)
    meta["sample_seed"] = 123456789
    gold["ddim.sample_nocfg"] = ae.ddim_sample(dit, z, meta["sample_seed"], 1.0)
    s = ae.ddim_sample(dit, z, meta["sample_seed"], cfg.action_expert.cfg_scale)
    gold["ddim.sample_cfg"] = s
    a = STATS["fixture_dataset"]["action"]
    gold["actions"] = ae.unnormalize(s, a["q01"], a["q99"], a["mask"])
    save_file(gold, f"{OUT}/golden.safetensors")
    with open(f"{OUT}/golden.json", "w") as f:
        json.dump(meta, f, indent=1, ensure_ascii=False)
    print("wrote", OUT, {k: list(v.shape) for k, v in gold.items()})


if __name__ == "__main__":
    main()
