"""One training-time policy step t of an episode, in the order the C++
pipeline runs it (MODEL.md "One step"), but differentiable end to end:

  X_t = projector(ViTs(o_t))                              (encoder)
  I   = embed_tokens(prompt ids)                          (encoder)
  Q_t = B([X_t; I; Q_init]),  q_t = mean(Q_t)             (seeker, eq. 6)
  Z_v = top-K(q_t, short vault), Z_c = top-K(q_t, long)   (eq. 7; selection not differentiated)
  M_short = F_v([Q_t; Z_v; T_v]), M_long = F_c(...)       (condenser, eq. 8)
  s_t = state_projector(q_t normalised)                   (encoder; only when the config declares a state)
  Z_action = LLaMA(S_t)[-N_a:]                            (weaver, eq. 9)
  write C_s(X_t) -> short vault, Z_action -> long vault   (curator, eq. 3-5)

The vaults are GradVaults: values written at earlier steps of the current
window still carry their graph, so the loss at step t reaches C_s and the
whole step-t' < t forward through the memory read.

memory.consumer weaver_raw weaves Z_v / Z_c themselves in place of
M_short / M_long (no condenser). Ablations (lamem_ref/ablations.py): the VLM
sees no memory tokens; policy_side hands [M_short; M_long] and raw_retrieval
hands [Z_v; Z_c] to the action expert as extra tokens.
"""

import torch

from lamem_ref import memory as mem
from lamem_ref.vision import encode_image
from lamem_train.variants import raw_memory


def step(model, cfg, mode, short, long_, t, image, ids, trace=None, state=None):
    """Returns (Z_action [N_a, C], extra DiT tokens [n, hidden] or None).
    With a dict as trace, trace["x_t"] is set to X_t, trace["attn"] to the
    last LLM layer's attention rows of the action queries [heads, N_a, T]
    (state: the normalised proprioceptive vector [S], or None)
    and trace["x_start"] to X_t's first index in the sequence, trace["h"] to
    the LLM's output over the whole sequence (training-only heads), trace["retrieved"][vault name] to the retrieved units
    (memory_probe.py) and trace["memory"] to [M_short; M_long] (the
    retrieved units themselves for raw_retrieval and weaver_raw; None
    without memory)."""
    m = cfg.memory
    raw = raw_memory(cfg)
    x = encode_image(model.vision, model.projector, image)
    if trace is not None:
        trace["x_t"] = x
    ids_t = torch.as_tensor(ids, dtype=torch.long)
    outs = {"short": None, "long": None}
    if m.use_short or m.use_long:
        instr = model.llm.embed_tokens(ids_t)
        q_t = model.seeker(x, instr)
        q = mem.row_mean(q_t.detach())
        empty = x.new_zeros(0, x.shape[1])
        for name, use, vault in (("short", m.use_short, short), ("long", m.use_long, long_)):
            if not use:
                continue
            idx, _, _ = mem.top_k(q, vault, m.top_k)
            if trace is not None:
                trace.setdefault("retrieved", {})[name] = [vault.units[i] for i in idx]
            z = mem.evidence([vault.units[i] for i in idx], model.seeker.cfg, empty)
            outs[name] = z if raw else getattr(model.condenser, name)(q_t, z)
    if trace is not None:
        trace["woven"] = (outs["short"], outs["long"])
        mem_tokens = [outs[k] for k in ("short", "long") if outs[k] is not None]
        trace["memory"] = torch.cat(mem_tokens, 0) if mem_tokens else None
    probs = [] if trace is not None else None
    s_t = model.state_projector(state)[None] if state is not None else None
    if trace is not None:
        trace["s_t"] = s_t
    if mode is None:
        z_action = model.weaver(model.llm, ids, x, outs["short"], outs["long"], probs=probs, s_t=s_t,
                                hidden=trace)
        extra = None
        n_mem = 0 if model.weaver.gated else sum(len(outs[k]) for k in ("short", "long") if outs[k] is not None)
    else:
        z_action = model.weaver(model.llm, ids, x, None, None, probs=probs, s_t=s_t)
        extra = model.policy_memory.tokens(outs["short"], outs["long"])
        n_mem = 0
    if trace is not None:
        trace["attn"] = probs[0][:, -z_action.shape[0]:]
        trace["x_start"] = 1 + n_mem  # after BOS and the memory tokens (weaver.py)
    if m.use_short:
        short.append_mean_key(t, model.curator(x))
    if m.use_long:
        long_.append_mean_key(t, z_action)
    return z_action, extra
