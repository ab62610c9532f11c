# The lab rig: NI PCI-6024E on a BNC-2120 (docs/lab-pc.md). Wiring, ground reference and
# the meter checks are in hardware/wiring.md. Check it with: tankctl check --rig lab-tank
name: lab-tank
description: level tank, PCI-6024E + BNC-2120, LT 4-20 mA via I/V to AI0, pump VFD from AO0
hardware:
  backend: daqmx
  device: Dev1               # as NI MAX names it (tankctl devices)
  product_type: PCI-6024E    # open refuses another device under this name; "" accepts any
  ai_channel: ai0            # BNC-2120 "AI 0" BNC: the I/V converter output (0-5 V)
  ao_channel: ao0            # BNC-2120 "AO 0" BNC: V/I converter -> 4-20 mA -> VFD
  terminal: DIFF             # BNC-2120 BNC inputs are differential (AI 0 + AI 8); wiring.md
  ai_min_v: -10.0            # ±10 V so NE43 fault signals (-1.25 V broken loop,
  ai_max_v: 10.0             # > 5.31 V over-range) stay visible
  ao_min_v: 0.0              # the E Series AO is ±10 V whatever is asked; the
  ao_max_v: 5.0              # output limits below are what keeps the pump in 0-5 V
  timeout_s: 0.5             # one read or write call
  watchdog: auto             # E Series has none: tankctl check reports "not available"
  watchdog_timeout_s: 1.0
  heartbeat:                 # the watchdog relay K1 in the VFD enable (wiring.md)
    line: Dev1/port0/line0   # P0.0: toggled once per cycle by the loop thread
    mode: required           # refuse to run if the line cannot be opened
    timeout_s: 0.5           # the relay module's timeout; at least 3 periods
    # readback_line: Dev1/port0/line1   # P0.1 on K1's aux NO contact: trips on a drop
# level_v = gain * (ai_raw_v - offset_v). Nominal I/V: 0 V = 0 %, 5 V = 100 %.
# tankctl check --rig lab-tank --calibrate rewrites only the two values below.
scaling:
  gain: 1.0
  offset_v: 0.0
output:
  u_min_v: 0.0
  u_max_v: 5.0
alarms:
  hh_pct: 90.0               # trips the pump (latched)
  h_pct: 80.0                # setpoints above H are refused
  l_pct: 5.0
  ll_pct: 2.0
  deadband_pct: 1.0
  delay_s: 2.0
validation:
  persistence_s: 0.5         # NE43 band violation longer than this trips
  stuck_s: 0.0               # a 12-bit reading of a real tank always moves a little; 0 = off
