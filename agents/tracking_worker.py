"""A tracking peer on its own thread: the owner submits step inputs and collects results."""

from __future__ import annotations

import queue
import threading
from typing import Generic, TypeVar

from agents.tracking_peer import StepInput, StepResult, TrackingPeer

__all__ = ["PeerWorker"]

D = TypeVar("D")


class PeerWorker(Generic[D]):
    """Runs a peer's steps on its own thread: submit step inputs, collect results.

    While idle the thread keeps servicing the peer's inbox (every ``resend_after_s``), so a
    neighbour that is still finishing a step gets its stalled rounds answered.
    """

    def __init__(self, peer: TrackingPeer[D]) -> None:
        self.peer = peer
        self._jobs: queue.SimpleQueue[StepInput | None] = queue.SimpleQueue()
        self._results: queue.SimpleQueue[StepResult[D] | BaseException] = queue.SimpleQueue()
        self._thread = threading.Thread(
            target=self._loop, name=f"track-{peer.config.agent_id}", daemon=True
        )

    def start(self) -> None:
        """Start the thread."""
        self._thread.start()

    def submit(self, job: StepInput) -> None:
        """Queue one step."""
        self._jobs.put(job)

    def result(self, timeout_s: float) -> StepResult[D]:
        """The next step's result; re-raises what the step raised.

        Raises:
            TimeoutError: No result within ``timeout_s``.
        """
        try:
            got = self._results.get(timeout=timeout_s)
        except queue.Empty:
            raise TimeoutError(f"{self.peer.config.agent_id}: no result in {timeout_s} s") from None
        if isinstance(got, BaseException):
            raise got
        return got

    def stop(self, timeout_s: float) -> bool:
        """Ask the thread to end and join it; return whether it ended."""
        self._jobs.put(None)
        self._thread.join(timeout_s)
        return not self._thread.is_alive()

    def _loop(self) -> None:
        while True:
            try:
                job = self._jobs.get(timeout=self.peer.config.resend_after_s)
            except queue.Empty:
                self.peer.service()
                continue
            if job is None:
                return
            try:
                self._results.put(self.peer.run_step(job))
            except Exception as exc:  # handed to the owner, who re-raises it
                self._results.put(exc)
