# Table 1 of Laware et al. 2023, for reproduction. These gains do NOT regulate the
# identified plant (Eq 29, 4 s dead time): every law settles into a limit cycle of
# about ±4-5 % level with the pump switching hard. See docs/laws.md.
name: paper
description: Table 1 gains (Laware et al. 2023); limit-cycles on the Eq 29 plant
provenance:
  source: Laware et al., ECTI-EEC 2023, Table 1
  notes: NTSMC Omega is not given in the paper; 0.035 as for TSMC. PID is not in the paper.
model: {a: 0.2744, b: 0.0061, c: 0.0049}   # Eq 30
derivative_tau_s: 1.0
ntsmc: {alpha: 0.1, beta: 0.35, h1: 3.8, h2: 2.068, h3: 0.5, h4: 2.75, k: 1.5, omega: 0.035}
tsmc: {p: 3, q: 1, beta: 0.2, w: 3.2, omega: 0.035, eps: 0.001}
smc: {gamma: 0.2, rho: 3.2, phi: 0.0}
