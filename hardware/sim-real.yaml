# A virtual tank with what a real pump rig has and the paper's plant does not, to rehearse
# commissioning on (identify --run, tune --from-model): √h outflow through a hand valve,
# a pump that gives no flow below 0.8 V, a VFD that slews 0.5 V/s and a noisier
# transmitter (5 mV rms = 0.1 % of span). docs/commissioning.md walks through it.
name: sim-real
description: virtual tank with √h outflow, 0.8 V pump dead zone, 0.5 V/s VFD ramp, 5 mV noise
hardware:
  backend: sim
  plant:
    model: torricelli        # area·dh/dt = q_in − k_valve·√h, calibrated to Eq 29 by a 3.5 V step
    identified_gain: 0.64
    identified_tau_s: 35.0
    identified_dead_time_s: 4.0
    step_v: 3.5
  actuator:
    dead_zone_v: 0.8         # no flow below it; full scale (5 V) unchanged
    ramp_v_per_s: 0.5        # the drive's applied voltage slews at most this fast
    full_scale_v: 5.0
  sensor:
    noise_rms_v: 0.005
    offset_v: 0.0
    ai_min_v: -10.0
    ai_max_v: 10.0
    bits: 12
  seed: 1
scaling:
  gain: 1.0
  offset_v: 0.0
output:
  u_min_v: 0.0
  u_max_v: 5.0
alarms:
  hh_pct: 90.0
  h_pct: 80.0
  l_pct: 5.0
  ll_pct: 2.0
  deadband_pct: 1.0
  delay_s: 2.0
validation:
  persistence_s: 0.5
  stuck_s: 0.0
  no_response_s: 20.0
  no_response_gain: 0.32
  no_response_drop_pct: 2.0
