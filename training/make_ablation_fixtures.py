#!/usr/bin/python3
"""Writes the golden fixtures of the Table-4 ablations' action expert
(tests/fixtures/ablation/): memory.consumer policy_side and raw_retrieval,
whose memory rows enter the DiT as extra conditioning tokens
(lamem_ref/ablations.py) and are sampled by lamem_train/sampling.py.

The DiT is the engine fixture's (tests/fixtures/engine/model.safetensors,
written by make_engine_fixtures.py); only the policy_memory.* weights are new,
so each file is small. One file per mode, <mode>.safetensors (F32):

  policy_memory.embed.weight, .bias, policy_memory.pos    seeded weights (the C++
                                     test merges them into the engine fixture's model)
  z_action, dit_x                    Z_action and the noisy actions of the one-forward case
  <case>.short, <case>.long          memory rows (absent when a case has 0 rows)
  <case>.eps50                       dit_forward at t = 50 with the case's extra tokens
  <case>.sample_cfg1, .sample_cfg15  sample_chunk with cfg 1 and 1.5 (seed sample_seed)

metadata: mode, cases (JSON {case: [short rows, long rows]}), sample_seed, and
tiny_parameters: numel of build_model.build(configs/tiny.json, mode) (the C++
ParameterCount must agree).

Cases: policy_side "full" (L_s, L_l rows); raw_retrieval "full" (K units per
vault), "partial" (1 unit each: the long rows keep their slots after the short
maximum), "short_only" (the long vault still empty), "empty" (step 0: equals the
plain DiT).

weaver_raw.safetensors (memory.consumer weaver_raw: the retrieved units woven
into S_t, lamem_train/policy_step.py) holds, for raw_retrieval's cases, the
rows and <case>.z_action, the engine fixture's weaver over
[BOS; Z_v + b_s; Z_c + b_l; X_t; I; Q_action] (eq. 9 with the units for
M_short / M_long); no policy_memory.*; tiny_parameters of configs/tiny.json
with that consumer.

Usage: /usr/bin/python3 training/make_ablation_fixtures.py [OUT_DIR]
       /usr/bin/python3 training/make_ablation_fixtures.py --check tests/fixtures/ablation   (ctest ablation_fixtures_check)
"""

import json
import os
import struct
import sys
import tempfile

try:
    import torch
except ImportError:  # ctest treats 77 as "skipped"
    print("make_ablation_fixtures: torch is not available (use Debian's /usr/bin/python3)")
    sys.exit(77)

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
sys.path.insert(0, HERE)
from lamem_ref.ablations import PolicyMemory, dit_forward  # noqa: E402
from lamem_ref.action_expert import DiT  # noqa: E402
from lamem_ref.config import load_config  # noqa: E402
from lamem_ref.model import LaMemVLA, randomize_  # noqa: E402
from lamem_ref.safetensors_io import load_file, save_file  # noqa: E402
from lamem_train.build_model import build  # noqa: E402
from lamem_train.sampling import sample_chunk  # noqa: E402
from lamem_train.variants import apply_variant  # noqa: E402

ENGINE = os.path.join(ROOT, "tests/fixtures/engine")
SEED = 20250101
SAMPLE_SEED = 987654321


def cases(cfg, mode):
    m, n_a = cfg.memory, cfg.llm.n_action_queries
    if mode == "policy_side":
        return {"full": (m.n_short_latents, m.n_long_latents)}
    return {"full": (m.top_k * m.n_short_tokens, m.top_k * n_a), "partial": (m.n_short_tokens, n_a),
            "short_only": (m.n_short_tokens, 0), "empty": (0, 0)}


def tiny_parameters(mode):
    cfg = load_config(os.path.join(ROOT, "configs/tiny.json"))
    if mode == "weaver_raw":  # a woven consumer: the config's, not a variant
        cfg.raw["memory"]["consumer"] = mode
        cfg, m = apply_variant(cfg, "full")
    else:
        cfg, m = apply_variant(cfg, mode)
        assert m == mode
    return sum(p.numel() for p in build(cfg, m, 0).parameters())


def case_rows(cfg, cs, g, out):
    """Yields (case, short rows, long rows), drawn from g in case order; the
    rows of a case that has any are stored in out as <case>.short / .long."""
    for name, (ns, nl) in cs.items():
        s = torch.randn(ns, cfg.llm.hidden, generator=g)
        l_ = torch.randn(nl, cfg.llm.hidden, generator=g)
        if ns:
            out[f"{name}.short"] = s
        if nl:
            out[f"{name}.long"] = l_
        yield name, s, l_


def weaver_raw(cfg, sd, gold_engine):
    """Z_action of the engine fixture's weaver over each case's raw units."""
    model = LaMemVLA(cfg, with_memory=False)
    model.load_state_dict(sd, strict=False)
    model.eval()
    with open(os.path.join(ENGINE, "golden.json")) as f:
        ids = json.load(f)["instructions"][0]["ids"]
    x_t = gold_engine["x_t"]
    g = torch.Generator().manual_seed(SEED + 20)
    cs = cases(cfg, "raw_retrieval")
    out = {}
    for name, s, l_ in case_rows(cfg, cs, g, out):
        out[f"{name}.z_action"] = model.weaver(model.llm, ids, x_t, s, l_)
    meta = {"mode": "weaver_raw", "cases": json.dumps(cs), "sample_seed": SAMPLE_SEED,
            "tiny_parameters": tiny_parameters("weaver_raw")}
    return out, meta


@torch.no_grad()
def generate(out_dir):
    os.makedirs(out_dir, exist_ok=True)
    cfg = load_config(os.path.join(ENGINE, "config.json"))
    sd = load_file(os.path.join(ENGINE, "model.safetensors"))
    gold_engine = load_file(os.path.join(ENGINE, "golden.safetensors"))
    dit = DiT(cfg.action_expert, cfg.llm.hidden, cfg.llm.n_action_queries)
    dit.load_state_dict({k[len("action_expert."):]: v for k, v in sd.items() if k.startswith("action_expert.")})
    dit.eval()
    z, x = gold_engine["z_action"], gold_engine["dit.x"]
    for i, mode in enumerate(("policy_side", "raw_retrieval")):
        pm = PolicyMemory(cfg, mode)
        randomize_(pm, SEED + i)
        g = torch.Generator().manual_seed(SEED + 10 + i)
        out = {f"policy_memory.{k}": v.clone() for k, v in pm.state_dict().items()}
        out["z_action"], out["dit_x"] = z, x
        cs = cases(cfg, mode)
        for name, s, l_ in case_rows(cfg, cs, g, out):
            extra = pm.tokens(s, l_)
            out[f"{name}.eps50"] = dit_forward(dit, x, 50, z, extra)
            out[f"{name}.sample_cfg1"] = sample_chunk(dit, z, extra, SAMPLE_SEED, 1.0)
            out[f"{name}.sample_cfg15"] = sample_chunk(dit, z, extra, SAMPLE_SEED, 1.5)
        meta = {"mode": mode, "cases": json.dumps(cs), "sample_seed": SAMPLE_SEED,
                "tiny_parameters": tiny_parameters(mode)}
        save_file(out, os.path.join(out_dir, f"{mode}.safetensors"), metadata=meta)
    out, meta = weaver_raw(cfg, sd, gold_engine)
    save_file(out, os.path.join(out_dir, "weaver_raw.safetensors"), metadata=meta)


def metadata(path):
    with open(path, "rb") as f:
        n = struct.unpack("<Q", f.read(8))[0]
        return json.loads(f.read(n)).get("__metadata__", {})


def close(new, old):
    """Equal up to float32 rounding on another CPU: a 10-step DDIM chunk of
    magnitude ~32 regenerated on an AMD EPYC host differs from the committed
    one by up to 1.3e-5 (3 ULP there), so the bound scales with the tensor's
    largest entry: 1e-6 + 2e-6 max|old|. A stale fixture (another model, seed
    or sampler) differs by O(1)."""
    return (new - old).abs().max().item() <= 1e-6 + 2e-6 * old.abs().max().item()


def check(ref_dir):
    with tempfile.TemporaryDirectory() as tmp:
        generate(tmp)
        bad = []
        for f in sorted(os.listdir(tmp)):
            path = os.path.join(ref_dir, f)
            if not os.path.exists(path):
                bad.append(f"{f}: missing from {ref_dir}")
                continue
            new, old = load_file(os.path.join(tmp, f)), load_file(path)
            if metadata(os.path.join(tmp, f)) != metadata(path):
                bad.append(f"{f}: metadata differs")
            for n in sorted(set(new) | set(old)):
                if n not in new or n not in old:
                    bad.append(f"{f}:{n}: only in one of them")
                elif new[n].shape != old[n].shape or not close(new[n], old[n]):
                    bad.append(f"{f}:{n}: differs")
        if bad:
            print("ablation fixtures are stale (rerun training/make_ablation_fixtures.py):")
            print("\n".join("  " + b for b in bad))
            return 1
        print(f"ablation fixtures in {ref_dir} match a fresh regeneration")
        return 0


if __name__ == "__main__":
    torch.set_num_threads(1)
    args = sys.argv[1:]
    if args and args[0] == "--check":
        sys.exit(check(args[1] if len(args) > 1 else os.path.join(ROOT, "tests/fixtures/ablation")))
    out = args[0] if args else os.path.join(ROOT, "tests/fixtures/ablation")
    generate(out)
    total = sum(os.path.getsize(os.path.join(out, f)) for f in os.listdir(out))
    print(f"wrote {out} ({total} bytes)")
