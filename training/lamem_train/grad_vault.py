"""A vault (paper eq. 4-5) whose values keep their autograd history, for
truncated backpropagation through the episode (training/notebook/training-recipes-1-19.md, "Unroll").

Same bookkeeping as lamem_ref.memory.Vault -- append, then while the vault
holds more than L units merge the adjacent pair with the highest key cosine
(ties: earliest) by averaging keys and values -- except that the value is
stored WITHOUT detaching, so a value written at step t (C_s(X_t) or H_action)
and read at step t' > t inside the same window passes gradients back to the
step-t computation. A merge is an average of tensors, so gradients flow
through merges too. Keys only feed cosine similarities (eq. 4 and the top-K
of eq. 7), which select units and are not differentiated (as in the paper),
so keys are stored detached.

Each unit also keeps `w`, the weight of every step in its value (a dict
step -> weight summing to 1: a merge averages two values, so it averages
their weights too); memory_probe.py reads it to tell how much of a
retrieved value comes from a given step. It takes no part in the model.

detach_() cuts the history at a window boundary: the units stay (the episode
goes on with the same memory), their values become leaves.

Not thread-safe; one per episode stream.
"""

from lamem_ref.memory import Vault, cosine, row_mean


class GradVault(Vault):
    def append_mean_key(self, step, value):
        if step <= self.last_step():
            raise ValueError(f"vault steps must increase: {step} after {self.last_step()}")
        self.units.append(dict(id=self.next_id, first=step, last=step, count=1,
                               key=row_mean(value.detach()), value=value, w={step: 1.0}))
        self.next_id += 1
        while len(self.units) > self.capacity:
            cos = [cosine(self.units[i]["key"], self.units[i + 1]["key"]) for i in range(len(self.units) - 1)]
            best = max(range(len(cos)), key=lambda i: (cos[i], -i))  # eq. 4, earliest on ties
            a, b = self.units[best], self.units[best + 1]
            merged = dict(id=self.next_id, first=a["first"], last=b["last"], count=a["count"] + b["count"],
                          key=(a["key"] + b["key"]) * 0.5,
                          value=(a["value"] + b["value"]) * 0.5,   # eq. 5, differentiable
                          w=_average(a.get("w"), b.get("w")))
            self.next_id += 1
            self.merges += 1
            self.units[best:best + 2] = [merged]

    def detach_(self):
        for u in self.units:
            u["value"] = u["value"].detach()

    def state(self):
        """Plain, picklable copy (values detached) for resumable training state."""
        return dict(capacity=self.capacity, next_id=self.next_id, merges=self.merges,
                    units=[dict(u, value=u["value"].detach().clone()) for u in self.units])

    @classmethod
    def from_state(cls, s):
        v = cls(s["capacity"])
        v.next_id, v.merges = s["next_id"], s["merges"]
        v.units = [dict(u) for u in s["units"]]
        return v


def _average(wa, wb):
    """Step weights of the average of two values (None: untracked, e.g. a
    unit restored from a state written before weights were kept)."""
    if wa is None or wb is None:
        return None
    out = {k: 0.5 * v for k, v in wa.items()}
    for k, v in wb.items():
        out[k] = out.get(k, 0.0) + 0.5 * v
    return out
