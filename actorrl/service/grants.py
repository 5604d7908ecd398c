"""What the coordinator let each agent do: the events it sent (by number) and each epoch's
cut, so that every message an agent sends can be checked against the event it answers.
"""

from __future__ import annotations

from dataclasses import dataclass

from actorrl.runtime import messages as msg


@dataclass(frozen=True)
class Grant:
    """One event that asks an agent for an answer: what it was and the time it allows."""

    kind: type
    epoch: int | None
    until: float
    upload: bool = False


class Grants:
    """Per agent: the answerable events sent, by number, and the cut of each epoch.

    ``first_seq`` is the first event number of this coordinator process: an answer to an
    older event (sent before a restart) cannot be checked against its event. In the epoch
    a restarted coordinator resumed (``resumed``), agents may already be ahead of its new
    advances: their positions are checked against bounds, not exactly. ``final`` holds the
    agents' final stops when the run had ended before the restart (the Finish events of the
    earlier process carried them): a report answering one of those is checked exactly.
    """

    def __init__(self, agents: int, first_seq: int = 1, resumed: int = -1,
                 final: dict[int, float] | None = None) -> None:
        self.first_seq = first_seq
        self.resumed = resumed
        self.final = dict(final or {})
        self.events: list[dict[int, Grant]] = [{} for _ in range(agents)]
        self.cuts: list[dict[int, float]] = [{} for _ in range(agents)]

    def sent(self, agent: int, seq: int, message: msg.Message) -> None:
        """Record event ``seq`` sent to ``agent`` (the transport's hook)."""
        if type(message) is msg.Advance:
            grant = Grant(msg.Advance, message.epoch, message.until, message.upload)
            if message.upload:
                self.cuts[agent][message.epoch] = message.until
        elif type(message) is msg.Pause:
            grant = Grant(msg.Pause, message.epoch, message.until)
            self.cuts[agent][message.epoch] = message.until
        elif type(message) is msg.Finish:
            grant = Grant(msg.Finish, None, message.until)
        else:
            return
        self.events[agent][seq] = grant

    def event(self, agent: int, seq: int) -> Grant | None:
        return self.events[agent].get(seq)

    def cut(self, agent: int, epoch: int) -> float | None:
        """Where ``agent`` stopped epoch ``epoch`` (None: not known to this process)."""
        return self.cuts[agent].get(epoch)

    def final_stop(self, agent: int, seq: int) -> float | None:
        """Where ``agent`` stops at the end of the run, if event ``seq`` is a Finish (of this
        process, or of an earlier one once the run had ended); None if not known."""
        grant = self.event(agent, seq)
        if grant is not None:
            return grant.until if grant.kind is msg.Finish else None
        return self.final.get(agent) if self.from_before(seq) else None

    def exact(self, epoch: int) -> bool:
        """True if this process saw every advance of ``epoch`` its agents answer."""
        return epoch > self.resumed

    def from_before(self, seq: int) -> bool:
        """True if event ``seq`` was sent by an earlier process of the coordinator."""
        return seq < self.first_seq
