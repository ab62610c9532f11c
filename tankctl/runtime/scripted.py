"""Operator actions at given run times: an experiment script for the runtime.

``ScheduledCommands`` is a ``Commands`` inbox that hands each command to the loop
in the first cycle whose time has reached it, so a lock-step run can do what an
operator would (MANUAL at a fixed output, an output step, back to AUTO, a
setpoint change) deterministically. The loop checks ``empty()`` every cycle and
then drains; both read the run time through ``now_s``.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable

from tankctl.runtime.loop import Command, Commands


class ScheduledCommands(Commands):
    def __init__(self, schedule: Iterable[tuple[float, Command]] = ()):
        super().__init__()
        self._pending = sorted(schedule, key=lambda item: item[0])
        self.now_s: Callable[[], float] = lambda: 0.0
        """Set to the runtime's clock, e.g. ``lambda: runtime.t_s``."""

    def bind(self, now_s: Callable[[], float]) -> None:
        self.now_s = now_s

    def _due(self, limit: int | None) -> list[Command]:
        now = self.now_s() + 1e-9
        due = [cmd for t, cmd in self._pending if t <= now][:limit]
        if due:
            self._pending = self._pending[len(due) :]
        return due

    def empty(self) -> bool:
        if self._pending and self._pending[0][0] <= self.now_s() + 1e-9:
            return False
        return super().empty()

    def drain(self, limit: int | None = None) -> list[Command]:
        due = self._due(limit)
        return due + super().drain(None if limit is None else limit - len(due))
