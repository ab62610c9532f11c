"""``tankctl devices``: the NI-DAQmx devices of this PC, or why none can be listed."""

from __future__ import annotations

import argparse
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from tankctl.hal.daqmx.driver import Driver


def register(sub: Any) -> None:
    p = sub.add_parser(
        "devices",
        help="list NI-DAQmx devices",
        description="List the NI-DAQmx devices of this PC (name, product type, serial), "
        "as NI MAX shows them, or say in one line what is missing.",
        epilog="Exit codes: 0 listed (even none), 2 the ni extra or the NI-DAQmx driver "
        "is missing.",
    )
    p.set_defaults(handler=main)


def render(driver: Driver) -> list[str]:
    version = driver.version()
    devices = driver.devices()
    lines = [f"NI-DAQmx {version}: {len(devices)} device(s)"]
    if not devices:
        lines.append(
            "  none found: check NI MAX (Devices and Interfaces), or create a simulated "
            "device there (docs/lab-pc.md)"
        )
    for d in devices:
        serial = f"serial {d.serial:X}" if d.serial else "no serial"
        simulated = "  NI MAX simulated" if d.simulated else ""
        lines.append(
            f"  {d.name:<12} {d.product_type:<16} {serial:<17} "
            f"ai {d.ai_channels:<3} ao {d.ao_channels}{simulated}"
        )
    return lines


def main(args: argparse.Namespace) -> int:
    from tankctl.hal.daqmx.driver import load_driver

    for line in render(load_driver()):
        print(line)
    return 0
