"""Hardware abstraction: one ``Rig`` protocol for the virtual tank and for NI-DAQmx.

The runtime calls, in this order every cycle: ``read(t_ns)`` then ``write(u_v)``.
``safe()`` drives the pump to 0 V and must work at any time, even after a
failed read or write. Backends: ``sim`` (``tankctl.hal.sim.rig``) and ``daqmx``
(``tankctl.hal.daqmx.rig``, NI-DAQmx through ``tankctl.hal.daqmx.driver``); both
pass the contract suite in tests/test_rig_contract.py.
"""

from __future__ import annotations

from enum import IntEnum
from typing import NamedTuple, Protocol


class Status(IntEnum):
    OK = 0
    SENSOR_FAULT = 1
    """The signal is outside the NAMUR NE43 band or not a number."""
    READ_ERROR = 2
    """The read itself failed (driver or device error)."""


class Reading(NamedTuple):
    ai_raw_v: float
    """Analog input volts as read (after the I/V converter)."""
    level_v: float
    """Level in volts of the 0–5 V span, after calibration."""
    status: Status
    message: str = ""


class Rig(Protocol):
    """One tank behind the loop: the virtual tank or the NI-DAQmx rig.

    The runtime calls ``open()`` once, then every cycle ``read(t_ns)`` and ``write(u_v)``
    in that order, and ``safe()`` then ``close()`` on every exit path.

    :ivar backend: ``"sim"`` or ``"daqmx"``, shown in the console and stored in the log.
    :ivar description: a one-line banner for the operator.
    """

    backend: str
    """'sim' or 'daqmx'."""
    description: str
    """For the operator banner: 'SIMULATED TANK (fopdt)', 'HARDWARE Dev1 (PCI-6024E)'."""

    def open(self) -> None:
        """Open the channels and write 0 V."""

    def read(self, t_ns: int) -> Reading:
        """Read the level for one cycle.

        :param t_ns: the cycle's deadline in ns since the start of the run (the sim
            advances its plant to it; hardware reads now).
        :returns: raw AI volts, calibrated level volts and a status; never raises for a
            bad signal (that is ``Status.SENSOR_FAULT``), raises ``ReadError`` when the
            read itself fails.
        """

    def write(self, u_v: float) -> None:
        """Drive the pump.

        :param u_v: pump command in volts; the backend clamps to its output limits
            again, so nothing outside them reaches the pump.
        """

    def safe(self) -> None:
        """Drive the pump to 0 V; a no-op before open. Raises ``WriteError`` only when
        0 V truly could not be written (a dead device): the runtime logs that and exits 1."""

    def close(self) -> None:
        """Release the channels (after ``safe``)."""
