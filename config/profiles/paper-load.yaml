# The paper's protocol, then a load step: -0.5 V at the pump's input from 1000 s on (a
# lost inflow, as a partly closed supply valve), 300 s to recover. What `tankctl tune`
# tunes the shipped default gains on (docs/control.md).
name: paper-load
description: paper protocol (Eq 29) + a -0.5 V pump-side load step at 1000 s
duration_s: 1300
setpoints:
  - {t_s: 0, pct: 40}
  - {t_s: 600, pct: 50}
disturbances:
  - {t_s: 800, duration_s: 10, level_pct: 1.2}
loads:
  - {t_s: 1000, u_v: -0.5}
