#!/usr/bin/python3
"""Writes the golden fixtures of the memory parity tests (tests/fixtures/memory/).

Run with Debian's torch:  /usr/bin/python3 training/make_memory_fixtures.py [OUT_DIR]
Check mode (registered as ctest memory_fixtures_check): regenerate into a
temporary directory and compare with the committed files:
    /usr/bin/python3 training/make_memory_fixtures.py --check tests/fixtures/memory

Files (safetensors, F32; integers are stored as exact F32):
  weights.safetensors    state_dict of lamem_ref.memory.MemoryWeights; metadata
                         "dims" = JSON of the sizes (the C++ test builds MemoryDims from it)
  pool.safetensors       adaptive average pooling cases (in_<i>, out_<i>; metadata "cases")
  curator.safetensors    x -> v (C_s, eq. 3) and its key
  seeker.safetensors     x, instr -> sequence (after all blocks), sequence_pre_last (after
                         all but the last), q_t, q_vec (eq. 6)
  condenser.safetensors  q_t, z_short, z_long -> m_short, m_long (eq. 8), and the
                         empty-vault outputs m_short_empty, m_long_empty
  sequence.safetensors   a 24-step episode with capacity 4 (merges happen): per-step
                         inputs, outputs, retrieval traces and the final vaults
  curator_residual.safetensors  x -> v of the same curator weights with
                         memory.curator_residual (v_s = P + SE(P))
  time_code.safetensors  the same episode read with memory.time_code = TIME_CODE
                         (m_short, m_long per step), and time codes of a few
                         (first, last) step ranges (codes, ranges)

Decisions C++ and PyTorch must make identically (a merge pair, a top-K set)
are required to win by more than MARGIN, else the seed is bumped: fp32
rounding differences between the two implementations can then never flip them.
"""

import dataclasses
import json
import math
import os
import struct
import sys
import tempfile

try:
    import torch
except ImportError:  # ctest treats 77 as "skipped"
    print("make_memory_fixtures: torch is not available (use Debian's /usr/bin/python3)")
    sys.exit(77)

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from lamem_ref.memory import (Curator, MemoryConfig, MemoryModule, MemoryWeights, row_mean,  # noqa: E402
                              slot_mask, time_code)
from lamem_ref.safetensors_io import save_file  # noqa: E402

MARGIN = 1e-4
STEPS = 24
N_IMAGE = 25      # 5 x 5 patch grid -> 2 x 2 pooled grid (overlapping windows)
N_INSTR = 6
N_ACTION = 3
TIME_CODE = 0.75


def cfg():
    return MemoryConfig(hidden=32, n_short_tokens=4, capacity=4, top_k=3, n_query_slots=4,
                        n_short_latents=3, n_long_latents=2, heads=4, mlp_ratio=2.0, blocks=2,
                        use_short=True, use_long=True, ln_eps=1e-6)


def write_safetensors(path, tensors, metadata=None):
    save_file(tensors, path, dtype="F32", metadata=metadata)


def read_safetensors(path):
    """Tensors and metadata (the check compares both)."""
    with open(path, "rb") as f:
        n = struct.unpack("<Q", f.read(8))[0]
        header = json.loads(f.read(n))
        data = f.read()
    meta = header.pop("__metadata__", {})
    out = {}
    for name, e in header.items():
        a, b = e["data_offsets"]
        out[name] = torch.frombuffer(bytearray(data[a:b]), dtype=torch.float32).reshape(e["shape"]) \
            if b > a else torch.zeros(e["shape"])
    return out, meta


def make_weights(c, seed):
    torch.manual_seed(seed)
    w = MemoryWeights(c)
    with torch.no_grad():
        for name, p in w.named_parameters():
            # Non-trivial LayerNorm affine params and slots, so the tests see them.
            if "norm" in name and name.endswith("weight"):
                p.copy_(1.0 + 0.2 * torch.randn_like(p))
            elif "norm" in name and name.endswith("bias"):
                p.copy_(0.1 * torch.randn_like(p))
            elif name.endswith("query_init") or name.endswith("slots"):
                p.copy_(0.5 * torch.randn_like(p))
    return w


def dims_json(c):
    return json.dumps({"hidden": c.hidden, "n_image_tokens": N_IMAGE, "n_action_tokens": N_ACTION,
                       "max_instruction_tokens": 16, "n_short_tokens": c.n_short_tokens,
                       "capacity": c.capacity, "top_k": c.top_k, "n_query_slots": c.n_query_slots,
                       "n_short_latents": c.n_short_latents, "n_long_latents": c.n_long_latents,
                       "heads": c.heads, "mlp_ratio": c.mlp_ratio, "blocks": c.blocks,
                       "use_short": c.use_short, "use_long": c.use_long, "ln_eps": c.ln_eps,
                       "param_count": None}, sort_keys=True)


def pool_cases(gen):
    import torch.nn.functional as F
    tensors, cases = {}, []
    for i, (gi, go, ch) in enumerate([(7, 3, 3), (7, 2, 3), (5, 2, 4), (4, 3, 2), (6, 6, 2), (16, 4, 3)]):
        x = torch.randn(gi * gi, ch, generator=gen)
        y = F.adaptive_avg_pool2d(x.t().reshape(1, ch, gi, gi), go).reshape(ch, go * go).t()
        tensors[f"in_{i}"] = x
        tensors[f"out_{i}"] = y
        cases.append({"grid_in": gi, "grid_out": go, "dim": ch})
    return tensors, {"cases": json.dumps(cases)}


def episode_inputs(c, gen):
    """Temporally correlated observations with occasional scene changes, so
    the adjacent-key cosines differ and merges pick varied pairs."""
    xs, hs = [], []
    x = torch.randn(N_IMAGE, c.hidden, generator=gen)
    h = torch.randn(N_ACTION, c.hidden, generator=gen)
    for t in range(STEPS):
        jump = t in (7, 15, 19)
        a = 0.0 if jump else 0.85
        x = a * x + math.sqrt(1 - a * a) * torch.randn(N_IMAGE, c.hidden, generator=gen)
        h = a * h + math.sqrt(1 - a * a) * torch.randn(N_ACTION, c.hidden, generator=gen)
        xs.append(x.clone())
        hs.append(h.clone())
    return torch.stack(xs), torch.stack(hs)


def generate(out_dir):
    os.makedirs(out_dir, exist_ok=True)
    torch.set_num_threads(1)  # reproducible sums
    c = cfg()
    for seed in range(100, 200):
        w = make_weights(c, seed)
        gen = torch.Generator().manual_seed(seed)
        xs, hs = episode_inputs(c, gen)
        instr = torch.randn(N_INSTR, c.hidden, generator=gen)
        mem = MemoryModule(w)
        rows = []
        ok = True
        for t in range(STEPS):
            ms, ml, tr = mem.read(t, xs[t], instr)
            if tr["short"]["margin"] < MARGIN or tr["long"]["margin"] < MARGIN:
                ok = False
                break
            mem.write(t, xs[t], hs[t])
            rows.append((ms, ml, tr))
        if ok and min(mem.short.min_merge_margin, mem.long.min_merge_margin) >= MARGIN:
            break
    else:
        raise SystemExit("no seed gave clear merge/top-K margins")

    sd = w.state_dict()
    n_params = sum(v.numel() for v in sd.values())
    dims = json.loads(dims_json(c))
    dims["param_count"] = n_params
    dims["seed"] = seed
    write_safetensors(os.path.join(out_dir, "weights.safetensors"), dict(sd),
                      {"dims": json.dumps(dims, sort_keys=True)})

    gen = torch.Generator().manual_seed(7)
    pt, pm = pool_cases(gen)
    write_safetensors(os.path.join(out_dir, "pool.safetensors"), pt, pm)

    with torch.no_grad():
        # Curator alone.
        x = torch.randn(N_IMAGE, c.hidden, generator=gen) * 2.0
        v = w.curator(x)
        write_safetensors(os.path.join(out_dir, "curator.safetensors"),
                          {"x": x, "v": v, "key": row_mean(v)})
        resid = Curator(dataclasses.replace(c, curator_residual=True))
        resid.load_state_dict(w.curator.state_dict())
        write_safetensors(os.path.join(out_dir, "curator_residual.safetensors"), {"x": x, "v": resid(x)})

        # Seeker alone: also the whole sequence after the blocks.
        x = torch.randn(N_IMAGE, c.hidden, generator=gen)
        ins = torch.randn(N_INSTR, c.hidden, generator=gen)
        seq = torch.cat([x, ins, w.seeker.query_init], 0)
        allow = slot_mask(N_IMAGE + N_INSTR, c.n_query_slots)
        pre_last = seq
        for i, blk in enumerate(w.seeker.blocks):
            seq = blk(seq, allow)
            if i + 2 == len(w.seeker.blocks):
                pre_last = seq
        q_t = w.seeker(x, ins)
        write_safetensors(os.path.join(out_dir, "seeker.safetensors"),
                          {"x": x, "instr": ins, "sequence": seq, "sequence_pre_last": pre_last,
                           "q_t": q_t, "q_vec": row_mean(q_t)})

        # Condenser alone, with full and empty evidence.
        z_s = torch.randn(c.top_k * c.n_short_tokens, c.hidden, generator=gen)
        z_l = torch.randn(c.top_k * N_ACTION, c.hidden, generator=gen)
        empty = torch.zeros(0, c.hidden)
        write_safetensors(os.path.join(out_dir, "condenser.safetensors"), {
            "q_t": q_t, "z_short": z_s, "z_long": z_l,
            "m_short": w.condenser.short(q_t, z_s), "m_long": w.condenser.long(q_t, z_l),
            "m_short_empty": w.condenser.short(q_t, empty), "m_long_empty": w.condenser.long(q_t, empty)})

    # The episode.
    k = c.top_k
    seq_t = {"x": xs, "h_action": hs, "instr": instr,
             "m_short": torch.stack([r[0] for r in rows]), "m_long": torch.stack([r[1] for r in rows])}
    for name in ("short", "long"):
        ids = torch.full((STEPS, k), -1.0)
        scores = torch.zeros(STEPS, k)
        sizes = torch.zeros(STEPS)
        for t, r in enumerate(rows):
            tr = r[2][name]
            ids[t, :len(tr["ids"])] = torch.tensor(tr["ids"], dtype=torch.float32)
            scores[t, :len(tr["scores"])] = torch.tensor(tr["scores"], dtype=torch.float32)
            sizes[t] = tr["size"]
        seq_t[f"{name}_ids"] = ids
        seq_t[f"{name}_scores"] = scores
        seq_t[f"{name}_sizes"] = sizes
        vault = getattr(mem, name)
        seq_t[f"{name}_units"] = torch.tensor([[u["id"], u["first"], u["last"], u["count"]]
                                               for u in vault.units], dtype=torch.float32)
        seq_t[f"{name}_keys"] = torch.stack([u["key"] for u in vault.units])
        seq_t[f"{name}_values"] = torch.stack([u["value"] for u in vault.units])
        seq_t[f"{name}_merges"] = torch.tensor([float(vault.merges)])
    write_safetensors(os.path.join(out_dir, "sequence.safetensors"), seq_t,
                      {"steps": str(STEPS), "margin": repr(MARGIN)})

    # The same episode with the time code on: only the condensers' inputs change.
    timed = MemoryModule(w)
    timed.cfg = dataclasses.replace(c, time_code=TIME_CODE)
    out = []
    for t in range(STEPS):
        ms, ml, _ = timed.read(t, xs[t], instr)
        timed.write(t, xs[t], hs[t])
        out.append((ms, ml))
    ranges = [(0, 0), (3, 7), (120, 161), (0, 999)]
    write_safetensors(os.path.join(out_dir, "time_code.safetensors"), {
        "m_short": torch.stack([o[0] for o in out]), "m_long": torch.stack([o[1] for o in out]),
        "ranges": torch.tensor(ranges, dtype=torch.float32),
        "codes": torch.stack([time_code(a, b, c.hidden, TIME_CODE) for a, b in ranges])},
        {"steps": str(STEPS), "time_code": repr(TIME_CODE)})
    return seed


def check(ref_dir):
    with tempfile.TemporaryDirectory() as tmp:
        generate(tmp)
        bad = []
        for f in sorted(os.listdir(tmp)):
            new, nm = read_safetensors(os.path.join(tmp, f))
            path = os.path.join(ref_dir, f)
            if not os.path.exists(path):
                bad.append(f"{f}: missing from {ref_dir}")
                continue
            old, om = read_safetensors(path)
            if nm != om:
                bad.append(f"{f}: metadata differs")
            if sorted(new) != sorted(old):
                bad.append(f"{f}: tensor names differ")
                continue
            for n in new:
                if new[n].shape != old[n].shape:
                    bad.append(f"{f}:{n}: shape {list(old[n].shape)} -> {list(new[n].shape)}")
                # 1e-6 plus a few float32 ULPs of the tensor's largest entry: another CPU's libm and
                # GEMM kernels round differently (make_ablation_fixtures.py's check does the same)
                elif new[n].numel() and (new[n] - old[n]).abs().max().item() > 1e-6 + 2e-6 * old[n].abs().max().item():
                    bad.append(f"{f}:{n}: max diff {(new[n] - old[n]).abs().max().item():.3g}")
        if bad:
            print("memory fixtures are stale (rerun training/make_memory_fixtures.py):")
            print("\n".join("  " + b for b in bad))
            return 1
        print(f"memory fixtures in {ref_dir} match a fresh regeneration")
        return 0


if __name__ == "__main__":
    args = sys.argv[1:]
    if args and args[0] == "--check":
        sys.exit(check(args[1] if len(args) > 1 else "tests/fixtures/memory"))
    out = args[0] if args else os.path.join(os.path.dirname(os.path.abspath(__file__)), "..",
                                            "tests", "fixtures", "memory")
    seed = generate(out)
    total = sum(os.path.getsize(os.path.join(out, f)) for f in os.listdir(out))
    print(f"wrote {out} (seed {seed}, {total} bytes)")
