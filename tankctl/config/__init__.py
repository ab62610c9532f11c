"""Typed, frozen configuration and where its files live (docs/configuration.md).

Each file owns its part:

- rig file (``hardware/NAME.yaml``): backend, plant (sim), sensor chain,
  scaling/calibration, output limits, alarms, sensor validation;
- gain set (``config/gains/NAME.yaml``): law model and law parameters;
- profile (``config/profiles/NAME.yaml``): setpoints, disturbances, faults,
  duration, plant override;
- run config (``config/run.yaml``): loop, logging and defaults for flags.

Command-line flags override them; the resolved result goes into every log.
"""

from tankctl.config.files import (
    available,
    load_file,
    load_gains,
    load_named,
    load_profile,
    load_rig,
    load_run_config,
    read_yaml,
    resolve,
    search_roots,
)
from tankctl.config.gains import GainSet, PredictorModel
from tankctl.config.profile import (
    Disturbance,
    FaultSpec,
    LoadStep,
    Profile,
    SetpointChange,
    ValveChange,
)
from tankctl.config.rig import (
    ActuatorSim,
    Alarms,
    DaqmxHardware,
    DaqmxHeartbeat,
    FopdtPlant,
    Hardware,
    Plant,
    RigConfig,
    Scaling,
    SecondOrderPlant,
    SensorSim,
    SimHardware,
    SimHeartbeat,
    TorricelliPlant,
    Validation,
    heartbeat_period_refusal,
)
from tankctl.config.run import RunConfig, parse_speed
from tankctl.core.names import LAWS
from tankctl.laws.base import LawModel, OutputLimits
from tankctl.laws.ntsmc import NtsmcGains
from tankctl.laws.pid import PidGains
from tankctl.laws.smc import SmcGains
from tankctl.laws.smcr import SmcrGains
from tankctl.laws.tsmc import TsmcGains

__all__ = [
    "LAWS",
    "ActuatorSim",
    "Alarms",
    "DaqmxHardware",
    "DaqmxHeartbeat",
    "Disturbance",
    "FaultSpec",
    "FopdtPlant",
    "GainSet",
    "Hardware",
    "LawModel",
    "LoadStep",
    "NtsmcGains",
    "OutputLimits",
    "PidGains",
    "Plant",
    "PredictorModel",
    "Profile",
    "RigConfig",
    "RunConfig",
    "Scaling",
    "SecondOrderPlant",
    "SensorSim",
    "SetpointChange",
    "SimHardware",
    "SimHeartbeat",
    "SmcGains",
    "SmcrGains",
    "TorricelliPlant",
    "TsmcGains",
    "Validation",
    "ValveChange",
    "available",
    "heartbeat_period_refusal",
    "load_file",
    "load_gains",
    "load_named",
    "load_profile",
    "load_rig",
    "load_run_config",
    "parse_speed",
    "read_yaml",
    "resolve",
    "search_roots",
]
