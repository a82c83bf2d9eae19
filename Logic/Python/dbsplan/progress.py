"""Progress of a plan run: a stage counter, a bar within the stage, time left.

On a terminal the bar redraws in place; otherwise (CI logs, pipes) each stage
prints one line when it starts and one when it ends, so logs stay readable.
"""
import sys
import time

from vtkmodules.vtkCommonCore import vtkCommand


def _clock(seconds: float) -> str:
    seconds = max(0, int(round(seconds)))
    return f"{seconds // 60}:{seconds % 60:02d}"


class Progress:
    WIDTH = 24

    def __init__(self, total_stages: int, stream=None, enabled: bool = True):
        self.total = max(1, total_stages)
        self.stream = stream or sys.stderr
        self.enabled = enabled
        self.tty = enabled and hasattr(self.stream, "isatty") and self.stream.isatty()
        self.done = 0
        self.title = ""
        self.fraction = 0.0
        self.started = time.monotonic()
        self.stage_started = self.started
        self._last_draw = 0.0

    def start(self, title: str) -> None:
        self.title = title
        self.fraction = 0.0
        self.stage_started = time.monotonic()
        if self.tty:
            self._draw(force=True)
        elif self.enabled:
            print(f"[{self.done + 1}/{self.total}] {title} ...", file=self.stream, flush=True)

    def update(self, fraction: float) -> None:
        self.fraction = min(1.0, max(0.0, fraction))
        if self.tty:
            self._draw()

    def finish(self) -> float:
        seconds = time.monotonic() - self.stage_started
        self.done += 1
        if self.tty:
            self.stream.write("\r\033[K")
        if self.enabled:
            print(f"[{self.done}/{self.total}] {self.title}: {seconds:.2f} s", file=self.stream, flush=True)
        return seconds

    def watch(self, algorithm) -> None:
        """Forwards a VTK algorithm's ProgressEvent to the bar."""
        algorithm.AddObserver(vtkCommand.ProgressEvent,
                              lambda obj, event: self.update(obj.GetProgress()))

    def _draw(self, force: bool = False) -> None:
        now = time.monotonic()
        if not force and now - self._last_draw < 0.1:
            return
        self._last_draw = now
        filled = int(self.fraction * self.WIDTH)
        bar = "#" * filled + "." * (self.WIDTH - filled)
        elapsed = now - self.stage_started
        left = ""
        if 0.02 < self.fraction < 1.0:
            left = f", ~{_clock(elapsed * (1 - self.fraction) / self.fraction)} left"
        self.stream.write(f"\r\033[K[{self.done + 1}/{self.total}] {self.title} |{bar}| "
                          f"{self.fraction * 100:3.0f}% {_clock(elapsed)}{left}")
        self.stream.flush()
