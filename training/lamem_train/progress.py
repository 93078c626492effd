"""A dependency-free progress bar on stderr: iteration, loss (EMA), s/it
and ETA against the step or time budget, whichever ends first. On a
terminal it redraws one line; otherwise it prints a line every `every_s`.
Not thread-safe."""

import sys
import time


def _hms(s):
    s = int(max(0, s))
    return f"{s // 3600}:{s % 3600 // 60:02d}:{s % 60:02d}" if s >= 3600 else f"{s // 60:02d}:{s % 60:02d}"


class Progress:
    def __init__(self, total_steps, total_s, start_it, start_s, every_s=30.0, stream=sys.stderr):
        self.total_steps, self.total_s = total_steps, total_s
        self.stream, self.every_s = stream, every_s
        self.tty = stream.isatty()
        self.t0, self.it0, self.s0 = time.time(), start_it, start_s
        self.last_print = 0.0

    def update(self, it, loss, elapsed_s, force=False):
        now = time.time()
        done = it - self.it0
        rate = (now - self.t0) / done if done else float("nan")
        eta = []
        if self.total_steps:
            eta.append((self.total_steps - it) * rate)
        if self.total_s:
            eta.append(self.total_s - elapsed_s)
        eta_s = min(eta) if eta else float("nan")
        frac = it / self.total_steps if self.total_steps else (elapsed_s / self.total_s if self.total_s else 0.0)
        width = 24
        fill = int(width * min(1.0, max(0.0, frac)))
        bar = "#" * fill + "-" * (width - fill)
        total = f"/{self.total_steps}" if self.total_steps else ""
        line = (f"[{bar}] it {it}{total} loss {loss:.4f} {rate:.2f} s/it "
                f"elapsed {_hms(elapsed_s)} ETA {_hms(eta_s) if eta_s == eta_s else '?'}")
        if self.tty:
            self.stream.write("\r" + line + "   ")
            self.stream.flush()
        elif force or now - self.last_print >= self.every_s:
            self.stream.write(line + "\n")
            self.stream.flush()
            self.last_print = now

    def close(self):
        if self.tty:
            self.stream.write("\n")
            self.stream.flush()
