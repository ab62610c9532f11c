"""Operator commands that reach the loop through the command ring (``log.ring``): the
command file is read by the log writer process, not by a thread in the loop's process."""

from __future__ import annotations

import msgspec

from tankctl.log.ring import Rings
from tankctl.runtime.loop import Command, Commands


class RingCommands(Commands):
    """The loop's inbox: commands put in this process (console keys, signals, tests) and
    those the writer process stored in the command ring. ``empty`` is what the loop asks
    every cycle: a queue check and one 8-byte read, no system call."""

    def __init__(self, rings: Rings) -> None:
        super().__init__()
        self._rings = rings

    def empty(self) -> bool:
        return super().empty() and not self._rings.commands_waiting()

    def drain(self, limit: int | None = None) -> list[Command]:
        """This process's commands first, then the ring's: at most ``limit`` in all (the
        rest wait in the ring, whose producer holds back while it is full)."""
        out = super().drain(limit)
        room = None if limit is None else limit - len(out)
        if room == 0:
            return out
        for data in self._rings.drain_commands(room):
            try:
                kind, value, source = msgspec.json.decode(data)
            except (msgspec.DecodeError, ValueError):
                out.append(Command("invalid", f"unreadable command {data[:60]!r}", "file"))
                continue
            out.append(Command(str(kind), value, str(source)))
        return out
