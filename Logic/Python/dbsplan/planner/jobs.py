# DBSPlan — BSD 3-Clause licence, see LICENSE.
"""Long work of the planner in other processes, polled without Qt: the
first-session unit fields of a lead model and the exact solve of a lead
(dbsplan.livefield's workers). A process keeps the window's event loop free
whatever the wrapped filters do with the interpreter lock; cancelling sets
an event that the worker's progress observer turns into AbortExecute on the
mesher or solver (Documentation/HostApplications.md), and a worker that
does not stop within a few seconds is terminated.
"""
import multiprocessing
import queue as queue_module
from dataclasses import asdict

from .. import livefield

_CONTEXT = multiprocessing.get_context("spawn")


class Job:
    """One worker process; :meth:`poll` returns its new messages."""

    def __init__(self, target, *args):
        self.queue = _CONTEXT.Queue()
        self.abort = _CONTEXT.Event()
        self.process = _CONTEXT.Process(target=target, args=args + (self.queue, self.abort),
                                        daemon=True)
        self.process.start()
        self.progress = 0.0
        self.result = None     # ("done", value) or ("error", message) once finished
        self.cancelled = False

    def poll(self):
        """Reads the worker's messages; returns the final one once (else None)."""
        final = None
        while True:
            try:
                kind, value = self.queue.get_nowait()
            except queue_module.Empty:
                break
            if kind == "progress":
                self.progress = value
            else:
                self.result = final = (kind, value)
        if final is None and self.result is None and not self.process.is_alive():
            self.result = final = ("error", f"worker ended with exit code {self.process.exitcode}")
        return final

    def cancel(self, wait: float = 3.0) -> None:
        """Asks the worker to abort (AbortExecute), terminates it if it does not end."""
        self.cancelled = True
        self.abort.set()
        self.process.join(wait)
        if self.process.is_alive():
            self.process.terminate()
            self.process.join(1.0)


def precompute(settings: livefield.UnitSettings, folder) -> Job:
    return Job(livefield.precompute_worker, asdict(settings), str(folder))


def exact_solve(lead_state: dict, options: dict, lattice: dict, output) -> Job:
    return Job(livefield.exact_worker, lead_state, options, lattice, str(output))
