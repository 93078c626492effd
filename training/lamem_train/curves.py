"""Loss curves: the per-iteration log as CSV and a PNG (matplotlib, Agg).

plot(runs, path): runs is a list of (label, rows) with rows of
(iteration, elapsed_s, loss); draws the raw loss faintly and its EMA.
Several runs in one figure compare variants (training/lab/plot_curves.py).
"""

import csv

HEADER = ["iteration", "elapsed_s", "loss", "steps", "lr"]


def write_csv(path, rows):
    with open(path, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(HEADER)
        for r in rows:
            w.writerow(r)


def read_csv(path):
    with open(path) as f:
        rd = csv.reader(f)
        head = next(rd)
        if head[:3] != HEADER[:3]:
            raise ValueError(f"{path}: not a loss log (header {head})")
        return [(int(r[0]), float(r[1]), float(r[2])) + tuple(float(x) for x in r[3:]) for r in rd]


def ema(values, alpha=0.05):
    out, m = [], None
    for v in values:
        m = v if m is None else (1 - alpha) * m + alpha * v
        out.append(m)
    return out


def plot(runs, path, title="training loss (diffusion eps-MSE)"):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(figsize=(7, 4), dpi=110)
    for i, (label, rows) in enumerate(runs):
        if not rows:
            continue
        color = f"C{i}"
        it = [r[0] for r in rows]
        loss = [r[2] for r in rows]
        ax.plot(it, loss, color=color, alpha=0.2, linewidth=0.8)
        ax.plot(it, ema(loss), color=color, linewidth=1.6, label=f"{label} (EMA {ema(loss)[-1]:.3f})")
    ax.set_xlabel("iteration")
    ax.set_ylabel("loss")
    ax.set_yscale("log")
    ax.set_title(title)
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)
