"""The live progress display of `cell run` and `cell compile` on a terminal (rich); silent when not a TTY.

The compile is most of a short run's time: it shows each (part, nest) pair
scored and each throw solved as it goes, then the run each throw and trial.
"""

from __future__ import annotations

import math

_STEPS = {"score": "scoring nests", "goal": "solving throws"}


class Progress:
    """A callable ``progress(event, **info)`` for :func:`cell.run.run_job` and ``compile_job``; a no-op unless ``enabled``."""

    def __init__(self, enabled: bool):
        self.enabled = enabled
        self._progress = None
        self._task = None
        self._stage = ""
        self._running = False

    def __enter__(self) -> Progress:
        if self.enabled:
            from rich.console import Console
            from rich.progress import BarColumn, MofNCompleteColumn, Progress as Bar, TextColumn, TimeElapsedColumn

            self._progress = Bar(TextColumn("{task.description}"), BarColumn(), MofNCompleteColumn(), TimeElapsedColumn(),
                                 console=Console(stderr=True), transient=False)
            self._progress.start()
            self._task = self._progress.add_task("loading", total=None)
        return self

    def __exit__(self, *exc) -> None:
        if self._progress is not None:
            self._progress.stop()

    def __call__(self, event: str, **info) -> None:
        if self._progress is None:
            return
        bar, task = self._progress, self._task
        if event == "stage":
            self._stage = info["text"]
            bar.update(task, description=self._stage)
        elif event == "compile":
            text = f"{self._stage}: {_STEPS[info['step']]}"
            g = info.get("goal")
            if g is not None:
                text += f" (#{g.order} {g.part} → {g.target or '—'}{'' if g.feasible else ': no throw'})"
            bar.update(task, total=info["total"], completed=info["done"], description=text)
        elif event == "goal":
            g = info["goal"]
            if not self._running:  # the compile's count is done: count the throws from 0
                self._running = True
                bar.reset(task, total=info["total"])
            bar.update(task, total=info["total"], description=f"#{g.order} {g.part} → {g.target or '—'}: learning")
        elif event == "trial":
            g, t = info["goal"], info["trial"]
            e = t.error_measured
            err = f"{e.position_m * 1e3:.2f} mm, {math.degrees(e.phi_rad):.3f}°" if e is not None else "no measurement"
            bar.update(task, description=f"#{g.order} {g.part} → {g.target}: trial {t.index} ({err})")
        elif event == "done":
            o = info["outcome"]
            verdict = "placed" if o.success else f"FAILED ({o.reason})"
            bar.console.print(f"#{o.order} {o.part} → {o.target}: {verdict}")
            bar.advance(task)
