#!/usr/bin/python3
"""Can the short-term memory path learn to carry a memory task's answer at all?
(docs/RESULTS.md, "Ninth recipe")

The training runs of the eighth and ninth recipes never taught the memory to
carry the answer of cue or hidden to the decision steps. This drill takes
everything else away: the checkpoint's towers and projector are frozen and
run once (X_t of every step up to the last decision step is cached), the
long-term vault, the LLM and the action expert are left out, and only

  C_s (eq. 3) -> short vault (eq. 4-5) -> seeker top-K (eq. 6-7)
    -> F_v (eq. 8) -> a fresh goal pointer (perception.GoalPointer)

is trained, by the candidate cross-entropy at the decision steps alone
(lamem_train/decision.py), many epochs over a small set, AdamW, clip 1.0.
It prints the held-out candidate accuracy per epoch (chance about 0.33).
--tokens sets the curator's N_s (4: the checkpoint's own curator; another
square: a fresh one; 0: no curator, the vault stores X_t itself, 64 tokens,
the upper bound of what the unit can hold).

Usage: /usr/bin/python3 training/memory_drill.py --checkpoint runs/d1_s4/checkpoint \\
           --train data/probe_lin --test data/probe_mem --task cue --tokens 0 --epochs 6 --lr 3e-4
"""

import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from lamem_train import runtime_env  # noqa: E402

if __name__ == "__main__":
    runtime_env.ensure()

import argparse  # noqa: E402
import dataclasses  # noqa: E402
import time  # noqa: E402

import torch  # noqa: E402

from eval_open_loop import load_inputs  # noqa: E402
from lamem_ref import memory as mem  # noqa: E402
from lamem_ref.vision import encode_image  # noqa: E402
from lamem_train import decision, perception  # noqa: E402
from lamem_train.grad_vault import GradVault  # noqa: E402


@torch.no_grad()
def cache(model, cfg, tok, episodes, task):
    """-> [(X_t per step up to the last decision step, instruction embeddings,
    [(t, candidate patch indices, index of the goal among them)])]."""
    grid = cfg.image_size // cfg.vision[0].patch
    out = []
    for ep in episodes:
        if ep.task != task:
            continue
        dec = decision.decision_steps(ep, 3)
        if not dec:
            continue
        instr = model.llm.embed_tokens(torch.as_tensor(tok.encode(ep.instruction)))
        xs = [encode_image(model.vision, model.projector, ep.images[t]) for t in range(dec[-1] + 1)]
        items = []
        for t in dec:
            g, cands = decision.candidates(ep, t)
            cells, _ = perception._cell(ep.objects[t][cands, 2:4], cfg.image_size, grid)
            items.append((t, cells, cands.index(g)))
        out.append((xs, instr, items))
    return out


class Drill:
    def __init__(self, model, cfg, tokens):
        self.cfg = cfg
        self.seeker, self.former = model.seeker, model.condenser.short
        self.curator = None
        if tokens:
            self.curator = mem.Curator(dataclasses.replace(model.curator.cfg, n_short_tokens=tokens))
            if tokens == cfg.memory.n_short_tokens:
                self.curator.load_state_dict(model.curator.state_dict())
        self.pointer = perception.GoalPointer(cfg.llm.hidden)
        self.params = (list(self.seeker.parameters()) + list(self.former.parameters()) +
                       list(self.pointer.parameters()) + (list(self.curator.parameters()) if self.curator else []))

    def episode(self, ep):
        """-> (mean candidate cross-entropy over the decision steps, hits)."""
        xs, instr, items = ep
        vault = GradVault(self.cfg.memory.capacity)
        dec = {t: (c, g) for t, c, g in items}
        losses, hits = [], []
        for t, x in enumerate(xs):
            if t in dec:
                q_t = self.seeker(x, instr)
                idx, _, _ = mem.top_k(mem.row_mean(q_t.detach()), vault, self.cfg.memory.top_k)
                m = self.former(q_t, torch.cat([vault.units[i]["value"] for i in idx], 0))
                cells, g = dec[t]
                logits = self.pointer(m[None], x[None])[0][cells]
                losses.append(torch.nn.functional.cross_entropy(logits[None], torch.tensor([g])))
                hits.append(int(logits.argmax()) == g)
            vault.append_mean_key(t, self.curator(x) if self.curator else x)
        return torch.stack(losses).mean(), hits

    @torch.no_grad()
    def accuracy(self, data):
        hits = [h for ep in data for h in self.episode(ep)[1]]
        return sum(hits) / max(1, len(hits))


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--checkpoint", required=True)
    ap.add_argument("--train", required=True, help="demonstrations to fit")
    ap.add_argument("--test", required=True, help="held-out demonstrations")
    ap.add_argument("--task", default="cue", choices=sorted(decision.CANDIDATE_KIND))
    ap.add_argument("--tokens", type=int, default=4, help="curator N_s (a square), 0: store X_t itself")
    ap.add_argument("--epochs", type=int, default=6)
    ap.add_argument("--lr", type=float, default=3e-4)
    ap.add_argument("--threads", type=int, default=1)
    args = ap.parse_args()
    torch.set_num_threads(args.threads)
    torch.manual_seed(0)  # before loading: building the model draws from it, then the fresh heads do
    model, cfg, _, _, _, tok, train_eps = load_inputs(args.checkpoint, args.train, 0, "memory_drill.py")
    test_eps = load_inputs(args.checkpoint, args.test, 0, "memory_drill.py")[-1]
    t0 = time.time()
    train, test = cache(model, cfg, tok, train_eps, args.task), cache(model, cfg, tok, test_eps, args.task)
    if not train or not test:
        sys.exit(f"memory_drill.py: no {args.task} episode with a decision step in --train or --test")
    print(f"{len(train)} train / {len(test)} test {args.task} episodes, X_t cached in {time.time() - t0:.0f} s",
          flush=True)
    drill = Drill(model, cfg, args.tokens)
    opt = torch.optim.AdamW(drill.params, lr=args.lr, weight_decay=0.01)
    print(f"epoch 0: held-out candidate accuracy {drill.accuracy(test):.3f}", flush=True)
    gen = torch.Generator().manual_seed(0)
    for e in range(args.epochs):
        t0, total = time.time(), 0.0
        for i in torch.randperm(len(train), generator=gen).tolist():
            loss, _ = drill.episode(train[i])
            opt.zero_grad()
            loss.backward()
            torch.nn.utils.clip_grad_norm_(drill.params, 1.0)
            opt.step()
            total += float(loss)
        print(f"epoch {e + 1}: train loss {total / len(train):.3f} (ln 3 = 1.099), held-out candidate accuracy "
              f"{drill.accuracy(test):.3f} ({time.time() - t0:.0f} s)", flush=True)


if __name__ == "__main__":
    main()
