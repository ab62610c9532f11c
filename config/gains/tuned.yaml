# Gain set 'tuned': gains that regulate the Eq 29 and Eq 31 plants (nominal-optimal)
#
# ntsmc: tankctl tune 2026-12-13T11:17:16Z, CMA-ES, plants eq29, eq31, seeds [1], budget 3200, seed 1, profile paper
# tsmc: tankctl tune 2026-12-13T11:40:25Z, CMA-ES, plants eq29, eq31, seeds [1], budget 3200, seed 1, profile paper
# smc: tankctl tune 2026-12-13T11:41:40Z, CMA-ES, plants eq29, eq31, seeds [1], budget 3200, seed 1, profile paper
# pid: tankctl tune 2026-12-13T11:26:42Z, CMA-ES, plants eq29, eq31, seeds [1], budget 3200, seed 1, profile paper
# smcr: published tuning of Camacho & Smith (2000) from the Eq 29 FOPDT model (K 0.64, tau 35 s, t0 4 s); not searched
#
# Per-law provenance (command, objective and weights, start values, metrics per plant)
# is under provenance.<law>. Use: tankctl run --controller LAW --gains NAME|PATH
name: tuned
description: gains that regulate the Eq 29 and Eq 31 plants (nominal-optimal)
provenance:
  ntsmc:
    tool: tankctl tune
    tankctl: 0.1.0
    git_commit: b3b15d021fac5190c5d7ef640725dca4eb7f991b
    date_utc: '2026-12-13T11:17:16Z'
    command: tankctl tune --controller ntsmc --profile paper --plants eq29,eq31 --seeds 1 --budget 3200
      --seed 1 --popsize 64
    controller: ntsmc
    profile: paper
    plants:
    - eq29
    - eq31
    seeds:
    - 1
    rig: sim
    noise_rms_v: 0.002
    period_s: 0.1
    budget: 3200
    seed: 1
    popsize: 64
    optimizer: CMA-ES (cma), log10 space, bounds h1 1e-07..10, h2 0.0001..10, h3 1e-05..10, h4 1e-05..10,
      k 0.0001..5, omega 0.001..10, derivative_tau_s 0.1..30
    evaluations: 3200
    generations: 50
    start:
      h1: 4.0e-05
      h2: 0.017
      h3: 0.003
      h4: 0.004
      k: 0.037
      omega: 0.36
      derivative_tau_s: 1.0
    objective:
      formula: mean over plants x seeds of IAE/iae_ref + tv*TV + clamp*t_clamp/T + settle*unsettled_steps
        + steady*max(0, dev - limit)/limit + fault*tripped
      weights:
        iae_ref: 43.0
        tv: 3.0
        clamp: 1.0
        settle: 1.0
        steady: 2.0
        steady_limit_pct: 0.3
        fault: 10.0
      value: 1.3060822646197752
      start_value: 2.338855874652483
      paper_value: 36.56477800334677
    metrics:
      eq29:
        iae: 53.04
        ise: 54.62
        tv_per_s: 0.03709
        clamp_s: 67.9
        at_max_s: 63.8
        initial_at_max_s: 40.1
        ov0_pct: 10.6
        ts0_s: 73.1
        tr0_s: 26.6
        ov1_pct: 26.21
        ts1_s: 106.2
        tr1_s: 14.9
        dev0_pct: 1.27
        steady_dev_pct: 0.293
        unsettled_steps: 0.0
        worst_settle_s: 106.2
        tripped: 0.0
        unmodelled: 0.0
      eq31:
        iae: 45.18
        ise: 47.18
        tv_per_s: 0.03169
        clamp_s: 53.8
        at_max_s: 48.6
        initial_at_max_s: 34.5
        ov0_pct: 12.3
        ts0_s: 63.2
        tr0_s: 23.5
        ov1_pct: 32.04
        ts1_s: 87.8
        tr1_s: 9.5
        dev0_pct: 1.27
        steady_dev_pct: 0.1953
        unsettled_steps: 0.0
        worst_settle_s: 87.8
        tripped: 0.0
        unmodelled: 0.0
  tsmc:
    tool: tankctl tune
    tankctl: 0.1.0
    git_commit: 905fc22f61b85df7af2e8c87785d9f9ddfddf4b0
    date_utc: '2026-12-13T11:40:25Z'
    command: tankctl tune --controller tsmc --profile paper --plants eq29:3,eq31 --seeds 1 --budget 3200
      --seed 1 --popsize 64
    controller: tsmc
    profile: paper
    plants:
    - eq29
    - eq31
    plant_weights:
    - 3.0
    - 1.0
    seeds:
    - 1
    rig: sim
    noise_rms_v: 0.002
    period_s: 0.1
    budget: 3200
    seed: 1
    popsize: 64
    optimizer: CMA-ES (cma), log10 space, bounds beta 0.001..2, w 0.0001..5, omega 0.001..10, eps 0.0001..1,
      derivative_tau_s 0.1..30
    evaluations: 3200
    generations: 50
    start:
      beta: 0.1115
      w: 0.06106
      omega: 1.666
      eps: 0.1064
      derivative_tau_s: 1.979
    objective:
      formula: mean over seeds, weighted mean over plants, of IAE/iae_ref + tv*TV + clamp*t_clamp/T +
        settle*unsettled_steps + steady*max(0, dev - limit)/limit + fault*tripped
      weights:
        iae_ref: 43.0
        tv: 3.0
        clamp: 1.0
        settle: 1.0
        steady: 2.0
        steady_limit_pct: 0.3
        fault: 10.0
      value: 7.237635608457688
      start_value: 84.33157336675178
      paper_value: 38.28527804732975
    metrics:
      eq29:
        iae: 71.24
        ise: 63.91
        tv_per_s: 0.2757
        clamp_s: 52.0
        at_max_s: 52.0
        initial_at_max_s: 0.0
        ov0_pct: 7.422
        ts0_s: 599.1
        tr0_s: 28.0
        ov1_pct: 14.68
        ts1_s: 199.4
        tr1_s: 15.8
        dev0_pct: 1.953
        steady_dev_pct: 0.918
        unsettled_steps: 0.0
        worst_settle_s: 599.1
        tripped: 0.0
        unmodelled: 0.0
      eq31:
        iae: 85.0
        ise: 57.5
        tv_per_s: 0.05125
        clamp_s: 40.4
        at_max_s: 40.4
        initial_at_max_s: 0.0
        ov0_pct: 13.77
        ts0_s: 91.2
        tr0_s: 24.4
        ov1_pct: 48.45
        ts1_s: null
        tr1_s: 9.3
        dev0_pct: 2.539
        steady_dev_pct: 1.172
        unsettled_steps: 1.0
        worst_settle_s: 200.0
        tripped: 0.0
        unmodelled: 0.0
  smc:
    tool: tankctl tune
    tankctl: 0.1.0
    git_commit: 905fc22f61b85df7af2e8c87785d9f9ddfddf4b0
    date_utc: '2026-12-13T11:41:40Z'
    command: tankctl tune --controller smc --profile paper --plants eq29:3,eq31 --seeds 1 --budget 3200
      --seed 1 --popsize 64
    controller: smc
    profile: paper
    plants:
    - eq29
    - eq31
    plant_weights:
    - 3.0
    - 1.0
    seeds:
    - 1
    rig: sim
    noise_rms_v: 0.002
    period_s: 0.1
    budget: 3200
    seed: 1
    popsize: 64
    optimizer: CMA-ES (cma), log10 space, bounds gamma 0.001..2, rho 0.0001..5, phi 0.001..10, derivative_tau_s
      0.1..30
    evaluations: 3200
    generations: 50
    start:
      gamma: 0.1307
      rho: 0.4416
      phi: 3.369
      derivative_tau_s: 1.636
    objective:
      formula: mean over seeds, weighted mean over plants, of IAE/iae_ref + tv*TV + clamp*t_clamp/T +
        settle*unsettled_steps + steady*max(0, dev - limit)/limit + fault*tripped
      weights:
        iae_ref: 43.0
        tv: 3.0
        clamp: 1.0
        settle: 1.0
        steady: 2.0
        steady_limit_pct: 0.3
        fault: 10.0
      value: 4.446930521762422
      start_value: 11.479394057636268
      paper_value: 48.34224419815892
    metrics:
      eq29:
        iae: 52.16
        ise: 54.51
        tv_per_s: 0.4203
        clamp_s: 54.1
        at_max_s: 54.1
        initial_at_max_s: 31.7
        ov0_pct: 0.3418
        ts0_s: 95.9
        tr0_s: 26.6
        ov1_pct: 1.942
        ts1_s: 99.1
        tr1_s: 15.0
        dev0_pct: 2.051
        steady_dev_pct: 0.1953
        unsettled_steps: 0.0
        worst_settle_s: 99.1
        tripped: 0.0
        unmodelled: 0.0
      eq31:
        iae: 75.67
        ise: 48.1
        tv_per_s: 0.4147
        clamp_s: 38.5
        at_max_s: 38.5
        initial_at_max_s: 27.3
        ov0_pct: 2.539
        ts0_s: null
        tr0_s: 23.5
        ov1_pct: 11.58
        ts1_s: null
        tr1_s: 9.0
        dev0_pct: 2.246
        steady_dev_pct: 1.074
        unsettled_steps: 2.0
        worst_settle_s: 600.0
        tripped: 0.0
        unmodelled: 0.0
  pid:
    tool: tankctl tune
    tankctl: 0.1.0
    git_commit: b3b15d021fac5190c5d7ef640725dca4eb7f991b
    date_utc: '2026-12-13T11:26:42Z'
    command: tankctl tune --controller pid --profile paper --plants eq29,eq31 --seeds 1 --budget 3200
      --seed 1 --popsize 64
    controller: pid
    profile: paper
    plants:
    - eq29
    - eq31
    seeds:
    - 1
    rig: sim
    noise_rms_v: 0.002
    period_s: 0.1
    budget: 3200
    seed: 1
    popsize: 64
    optimizer: CMA-ES (cma), log10 space, bounds kp 0.01..100, ki 0.0001..10, kd 0.0001..100, derivative_tau_s
      0.1..30
    evaluations: 3200
    generations: 50
    start:
      kp: 3.0
      ki: 0.1
      kd: 0.0
      derivative_tau_s: 1.0
    objective:
      formula: mean over plants x seeds of IAE/iae_ref + tv*TV + clamp*t_clamp/T + settle*unsettled_steps
        + steady*max(0, dev - limit)/limit + fault*tripped
      weights:
        iae_ref: 43.0
        tv: 3.0
        clamp: 1.0
        settle: 1.0
        steady: 2.0
        steady_limit_pct: 0.3
        fault: 10.0
      value: 1.4257595452230858
      start_value: 1.49898981070585
    metrics:
      eq29:
        iae: 50.63
        ise: 54.89
        tv_per_s: 0.08836
        clamp_s: 15.5
        at_max_s: 15.5
        initial_at_max_s: 11.9
        ov0_pct: 1.807
        ts0_s: 46.8
        tr0_s: 30.2
        ov1_pct: 6.796
        ts1_s: 73.6
        tr1_s: 19.4
        dev0_pct: 1.27
        steady_dev_pct: 0.1953
        unsettled_steps: 0.0
        worst_settle_s: 73.6
        tripped: 0.0
        unmodelled: 0.0
      eq31:
        iae: 47.95
        ise: 48.11
        tv_per_s: 0.08927
        clamp_s: 10.5
        at_max_s: 10.5
        initial_at_max_s: 10.4
        ov0_pct: 4.492
        ts0_s: 86.1
        tr0_s: 27.1
        ov1_pct: 14.56
        ts1_s: 78.8
        tr1_s: 15.2
        dev0_pct: 1.27
        steady_dev_pct: 0.1953
        unsettled_steps: 0.0
        worst_settle_s: 86.1
        tripped: 0.0
        unmodelled: 0.0
  smcr:
    source: published tuning of Camacho & Smith (2000) from the Eq 29 FOPDT model (K 0.64, tau 35 s, t0
      4 s); not searched
model:
  a: 0.2786
  b: 0.00714
  c: 0.00457
derivative_tau_s: 1.0
ntsmc:
  alpha: 0.1
  beta: 0.35
  h1: 1.001e-07
  h2: 0.0348
  h3: 3.989
  h4: 1.531e-05
  k: 0.1439
  omega: 6.982
  derivative_tau_s: 9.09
tsmc:
  p: 3
  q: 1
  beta: 0.2265
  w: 0.04468
  omega: 0.9041
  eps: 0.9769
  derivative_tau_s: 4.917
smc:
  gamma: 0.2881
  rho: 0.5475
  phi: 1.895
  derivative_tau_s: 29.99
pid:
  kp: 3.685
  ki: 0.1885
  kd: 0.0001016
  derivative_tau_s: 1.049
smcr:
  gain: 0.64
  tau_s: 35.0
  dead_time_s: 4.0
