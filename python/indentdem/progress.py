"""Progress of long stages and runs.

Every stage and run writes its progress to a small JSON file next to its results
(``progress.json``), at most once a second. A :class:`Monitor` in the main process reads
them all, so it shows runs in worker processes, or on a Dask cluster with a shared
folder, the same way as runs in the main process: live bars on a terminal (rich), and a
heartbeat line every 30 s in a batch log.
"""

from __future__ import annotations

import json
import sys
import threading
import time
from collections import deque
from pathlib import Path

from indentdem.io import atomic

PROGRESS_FILE = "progress.json"

#: A progress file not rewritten for this long [s] belongs to no running stage or run (one
#: stopped earlier that a resumed study has not reached yet), and is not shown. A running
#: one is rewritten about once a second.
STALE_S = 120.0


class ProgressFile:
    """Writes one stage's or run's progress (rate-limited to once per ``every`` seconds).

    The rate (steps/s) and the ETA are those of the last ``window_s`` seconds of the current
    ``stage``. Of the current stage: the bed's one file goes through settle, consolidate and
    relax, which differ in speed, and only some report a ``fraction``. Of the last minutes:
    a fraction need not grow evenly (the consolidation's, the piston stress over its
    target, rose from 9 % to 95 % in the last 17 of the paper bed's 27.5 minutes), and the
    machine's speed drifts.
    """

    def __init__(self, path: str | Path, label: str, every: float = 1.0, window_s: float = 300.0) -> None:
        self.path = Path(path)
        self.label = label
        self.every = every
        self.window_s = window_s
        self._last = 0.0
        self._stage: str | None = None
        self._history: deque[tuple[float, int, float | None]] = deque()  # (monotonic s, steps, fraction)

    def update(self, *, stage: str, steps: int, t_s: float, fraction: float | None = None,
               h_over_r: float | None = None, force: bool = False, **extra) -> None:
        now = time.monotonic()
        h = self._history
        if stage != self._stage:
            self._stage = stage
            h.clear()
        if not h:
            h.append((now, steps, fraction))
        if not force and now - self._last < self.every:
            return
        self._last = now
        if h[-1][0] != now:
            h.append((now, steps, fraction))
        while len(h) > 2 and h[1][0] <= now - self.window_s:
            h.popleft()  # h[0] stays the last sample at least window_s old
        t0, steps0, f0 = h[0]
        elapsed = now - t0
        rate = (steps - steps0) / elapsed if elapsed > 0 else 0.0
        eta = None
        if fraction is not None and f0 is not None and 0 < fraction < 1 and elapsed > 0:
            gained = fraction - f0
            if gained > 0:
                eta = elapsed * (1.0 - fraction) / gained
        data = {"label": self.label, "stage": stage, "steps": steps, "t_s": t_s, "fraction": fraction,
                "h_over_r": h_over_r, "steps_per_s": rate, "eta_s": eta, "updated": time.time(), **extra}
        try:
            atomic.write_json(self.path, data)
        except Exception:  # progress is never worth failing a run for
            pass


def hms(s: float | None) -> str:
    """Seconds as h:mm:ss ("?" for None)."""
    if s is None:
        return "?"
    s = int(s)
    return f"{s // 3600}:{s % 3600 // 60:02d}:{s % 60:02d}"


def describe(p: dict) -> str:
    parts = [f"{p.get('label')}: {p.get('stage')}", f"t = {1e3 * (p.get('t_s') or 0):.2f} ms"]
    if p.get("h_over_r") is not None:
        parts.append(f"h/r_i = {p['h_over_r']:.3f}")
    parts.append(f"{p.get('steps_per_s') or 0:,.0f} steps/s")
    if p.get("fraction") is not None:
        parts.append(f"{100 * p['fraction']:.0f} %")
        # "in": a time left, not a clock time (the heartbeat lines start with one).
        parts.append(f"ETA in {hms(p.get('eta_s'))}")
    return ", ".join(parts)


class Monitor:
    """Shows the progress files under ``root`` until stopped (a background thread)."""

    def __init__(self, root: str | Path, *, live: bool | None = None, heartbeat_s: float = 30.0,
                 stream=None) -> None:
        self.root = Path(root)
        self.stream = stream or sys.stderr
        self.live = self.stream.isatty() if live is None else live
        self.heartbeat_s = heartbeat_s
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._loop, daemon=True)
        self._done: set[str] = set()

    def __enter__(self) -> Monitor:
        self._thread.start()
        return self

    def __exit__(self, *exc) -> None:
        self._stop.set()
        self._thread.join(timeout=5)

    def _read(self) -> list[dict]:
        out = []
        for f in sorted(self.root.rglob(PROGRESS_FILE)):
            try:
                d = json.loads(f.read_text())
            except (OSError, ValueError):
                continue
            if not d.get("finished") and time.time() - float(d.get("updated", 0.0)) <= STALE_S:
                out.append(d)
        return out

    def _loop(self) -> None:
        if self.live:
            self._live_loop()
        else:
            self._heartbeat_loop()

    def _heartbeat_loop(self) -> None:
        while not self._stop.wait(self.heartbeat_s):
            stamp = time.strftime("%H:%M:%S")
            for p in self._read():
                print(f"[{stamp}] {describe(p)}", file=self.stream, flush=True)

    def _live_loop(self) -> None:
        from rich.console import Console
        from rich.progress import BarColumn, Progress, TextColumn, TimeRemainingColumn

        console = Console(file=self.stream)
        with Progress(TextColumn("{task.description}"), BarColumn(), TextColumn("{task.fields[info]}"),
                      TimeRemainingColumn(), console=console, transient=False) as bars:
            tasks: dict[str, int] = {}
            while not self._stop.wait(0.5):
                for p in self._read():
                    label = str(p.get("label"))
                    if label not in tasks:
                        tasks[label] = bars.add_task(label, total=1.0, info="")
                    frac = p.get("fraction")
                    bars.update(tasks[label], completed=frac if frac is not None else 0.0,
                                description=f"{label} ({p.get('stage')})",
                                info=describe(p).split(": ", 1)[-1])
