"""What sits between the measurement and a law, each element with its scalar form (the
runtime's) and its array form (the batch simulator's) side by side: the derivative
filter, the setpoint path and the Smith predictor (docs/architecture.md, element table).
"""
