"""The tick protocol of the lockstep graph, shared by every node that answers the simulator.

A tick is a new state stamp (sim time, ns). A node answers each tick exactly once; when the
simulator repeats a state (it has no complete answer for it yet, e.g. an answer went out before the
simulator had matched the answering publisher), the node publishes the identical answer again, so a
repeated state never becomes a second, different answer.
"""

from __future__ import annotations

from typing import Generic, TypeVar

A = TypeVar("A")


class TickSync(Generic[A]):
    """Which state stamps are new ticks, and the answer to repeat for a repeated one."""

    def __init__(self) -> None:
        self.last_ns = -1  # the newest tick taken (answered or being answered)
        self._answer: A | None = None
        self._answer_ns = -1

    def repeat(self, ns: int) -> A | None:
        """The answer already given to tick ``ns``, when ``ns`` is the newest tick taken."""
        return self._answer if self._answer is not None and ns == self.last_ns == self._answer_ns else None

    def is_new(self, ns: int) -> bool:
        """Whether the state stamped ``ns`` is a tick not yet taken (newer than every taken one)."""
        return ns > self.last_ns

    def take(self, ns: int) -> None:
        """Tick ``ns`` is being answered: it and older stamps are no longer new. (A pending tick
        answered after a newer one moves the mark back to it: the newer one's repeat is then new.)"""
        self.last_ns = ns

    def answered(self, ns: int, answer: A) -> None:
        """``answer`` is what tick ``ns`` got: a repeat of that state gets it again."""
        self._answer, self._answer_ns = answer, ns

    def release(self) -> None:
        """The newest tick taken was left unanswered: the simulator's repeat of it is a tick again."""
        self.last_ns = -1
