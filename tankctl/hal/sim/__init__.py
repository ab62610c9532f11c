"""The virtual tank: plant models, the sensor chain, injected faults, the output register."""
