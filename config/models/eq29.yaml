# Model file: the paper's identified plant (Eq 29), and the law model it implies by
# the paper's reduction e^-Ls ~ 1/(1+Ls): A = (T+L)/(T·L), B = 1/(T·L), C = K/(T·L).
# The paper's Eq 30 (A = 0.2744, B = 0.0061, C = 0.0049) is NOT this reduction of Eq 29
# (docs/laws.md); config/gains/paper.yaml keeps the paper's numbers, tuned.yaml uses these.
# `plant` loads as the virtual tank's plant (a profile's plant: block), `model` as a
# gain set's model: block. `tankctl identify -o FILE` writes files of this form.
name: eq29
description: the paper's identified plant (Eq 29)
provenance:
  source: Laware et al., ECTI-EEC 2023
plant: {model: fopdt, gain: 0.64, tau_s: 35, dead_time_s: 4}
model: {a: 0.278571, b: 0.00714286, c: 0.00457143}
