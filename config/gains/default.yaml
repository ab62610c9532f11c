# Gain set 'default': the run default: NTSMC tuned on what an engineer judges (overshoot, settling, load recovery, TV, no limit cycle) and robust over the 44-plant grid (docs/control.md); 'paper' reproduces Table 1
#
# ntsmc: see provenance
# tsmc: tankctl tune 2026-12-17T11:04:38Z, CMA-ES, plants eq29, eq31, torricelli, seeds [1], budget 96, seed 1, profile paper-load
# smc: tankctl tune 2026-12-13T11:39:03Z, CMA-ES, plants eq29, eq31, torricelli, seeds [1], budget 3200, seed 1, profile paper
# pid: tankctl tune 2026-12-13T11:42:11Z, CMA-ES, plants eq29, eq31, torricelli, seeds [1], budget 3200, seed 1, profile paper
# smcr: published tuning of Camacho & Smith (2000) from the Eq 29 FOPDT model (K 0.64, tau 35 s, t0 4 s); not searched
#
# Per-law provenance (command, objective and weights, start values, metrics per plant)
# is under provenance.<law>. Use: tankctl run --controller LAW --gains NAME|PATH
name: default
description: 'the run default: NTSMC tuned on what an engineer judges (overshoot, settling, load recovery,
  TV, no limit cycle) and robust over the 44-plant grid (docs/control.md); ''paper'' reproduces Table
  1'
provenance:
  ntsmc:
    tool: tankctl.batch.tune (the tankctl tune objective and optimizer) via scripts/tune_default.py
      --plain
    tankctl: 0.1.0
    git_commit: 55d0f2bfd09c628e6e412382a51b74b4d60143fa
    date_utc: '2026-12-17T10:41:00Z'
    command: python scripts/tune_default.py --start pi --plain --plants fopdt-0.64-35-4:4,fopdt-0.85-25-8,fopdt-0.64-50-8,fopdt-0.85-35-2,tank-0.64-35-8,tank-0.85-35-4
      --budget 480 --popsize 16 --sigma 0.12 --seed 1 (run as its first version, a scratch script with
      the same Study and tune calls)
    hand_edit: derivative_tau_s 5.712 -> 4.0 after the search (the 44-plant grid showed a 0.54 %
      half peak-to-peak cycle on tank-0.64-35-8 with 5.712 s; 0.44 % with 4.0 s; nominal IAE unchanged);
      the metrics below are the search's, before this edit
    controller: ntsmc
    profile: paper-load
    plants:
    - fopdt-0.64-35-4
    - fopdt-0.85-25-8
    - fopdt-0.64-50-8
    - fopdt-0.85-35-2
    - tank-0.64-35-8
    - tank-0.85-35-4
    plant_weights:
    - 4.0
    - 1.0
    - 1.0
    - 1.0
    - 1.0
    - 1.0
    seeds:
    - 1
    rig: sim
    period_s: 0.1
    budget: 480
    seed: 1
    popsize: 16
    optimizer: CMA-ES (cma), log10 space, bounds h1 1e-07..10, h2 0.0001..10, h3 1e-05..10, h4 1e-05..10,
      k 0.0001..5, omega 0.001..10, setpoint_weight 0.05..2, tracking_s 0.1..300, model_weight_a 0.001..1,
      model_weight_b 0.001..1, feedforward_weight 0.001..1, derivative_tau_s 0.1..30
    evaluations: 480
    generations: 30
    start_design: 'PI-equivalent start (docs/control.md): Kc 4 V/V -> h2 = Kc*C, Ti 20 s -> K/omega =
      1/Ti, Td 2 s -> model_weight_a = (K/omega - Kc*Td*C)/A, model_weight_b 0.001, setpoint_weight 0.8,
      tracking_s 5'
    start:
      h1: 1.0e-07
      h2: 0.01828
      h3: 1.0e-05
      h4: 1.0e-05
      k: 0.1
      omega: 2.0
      derivative_tau_s: 4.0
      setpoint_weight: 0.8
      tracking_s: 5.0
      model_weight_a: 0.04824
      model_weight_b: 0.001
    objective:
      formula: mean over seeds, weighted mean over plants, of IAE_target/iae_ref + overshoot*sum(overshoot/overshoot_ref)
        + settle*sum(settling/settle_ref) + load*sum(recovery/load_ref) + tv*TV/tv_ref + steady*max(0,
        steady - limit)/limit + cycle*max(0, cycle - limit)/limit + clamp*t_clamp/T + fault*tripped (docs/control.md)
      weights:
        iae_ref: 43.0
        overshoot: 1.0
        overshoot_ref_pct: 5.0
        settle: 0.5
        settle_ref_s: 60.0
        load: 0.5
        load_ref_s: 60.0
        tv: 0.3
        tv_ref: 0.1
        steady: 2.0
        steady_limit_pct: 0.3
        cycle: 5.0
        cycle_limit_pct: 0.3
        clamp: 0.0
        fault: 10.0
      value: 5.061235052295436
      start_value: 11.138384180355098
    metrics:
      fopdt-0.64-35-4:
        iae: 74.4
        ise: 70.52
        tv_per_s: 0.1084
        clamp_s: 0.0
        at_max_s: 0.0
        initial_at_max_s: 0.0
        ov0_pct: 0.475
        ts0_s: 75.4
        tr0_s: 46.1
        ov1_pct: 0.4449
        ts1_s: 87.6
        tr1_s: 49.8
        dev0_pct: 1.27
        dev1_pct: 1.66
        steady_dev_pct: 0.1953
        unsettled_steps: 0.0
        worst_settle_s: 87.8
        tripped: 0.0
        unmodelled: 0.0
        iae_target: 74.4
        rec0_s: 95.8
        loaddev0_pct: 1.642
        steady_pct: 0.07876
        cycle_pct: 0.1465
      fopdt-0.85-25-8:
        iae: 67.38
        ise: 62.94
        tv_per_s: 0.1127
        clamp_s: 1.0
        at_max_s: 1.0
        initial_at_max_s: 0.0
        ov0_pct: 0.09766
        ts0_s: 85.5
        tr0_s: 40.3
        ov1_pct: 0.4449
        ts1_s: 108.6
        tr1_s: 41.0
        dev0_pct: 1.465
        dev1_pct: 2.93
        steady_dev_pct: 0.293
        unsettled_steps: 0.0
        worst_settle_s: 108.7
        tripped: 0.0
        unmodelled: 0.0
        iae_target: 67.38
        rec0_s: 92.9
        loaddev0_pct: 2.876
        steady_pct: 0.1977
        cycle_pct: 0.1465
      fopdt-0.64-50-8:
        iae: 90.13
        ise: 94.27
        tv_per_s: 0.1094
        clamp_s: 6.0
        at_max_s: 6.0
        initial_at_max_s: 0.0
        ov0_pct: 5.114
        ts0_s: 132.7
        tr0_s: 40.9
        ov1_pct: 4.182
        ts1_s: 128.8
        tr1_s: 40.5
        dev0_pct: 1.367
        dev1_pct: 1.758
        steady_dev_pct: 0.4883
        unsettled_steps: 0.0
        worst_settle_s: 134.1
        tripped: 0.0
        unmodelled: 0.0
        iae_target: 90.13
        rec0_s: 95.8
        loaddev0_pct: 1.74
        steady_pct: 0.3944
        cycle_pct: 0.1465
      fopdt-0.85-35-2:
        iae: 65.53
        ise: 56.61
        tv_per_s: 0.1077
        clamp_s: 0.0
        at_max_s: 0.0
        initial_at_max_s: 0.0
        ov0_pct: 0.1642
        ts0_s: 75.0
        tr0_s: 45.3
        ov1_pct: 0.4449
        ts1_s: 84.6
        tr1_s: 48.0
        dev0_pct: 1.27
        dev1_pct: 1.758
        steady_dev_pct: 0.1953
        unsettled_steps: 0.0
        worst_settle_s: 87.8
        tripped: 0.0
        unmodelled: 0.0
        iae_target: 65.53
        rec0_s: 92.9
        loaddev0_pct: 1.669
        steady_pct: 0.09136
        cycle_pct: 0.1465
      tank-0.64-35-8:
        iae: 81.86
        ise: 83.08
        tv_per_s: 0.1106
        clamp_s: 3.2
        at_max_s: 3.2
        initial_at_max_s: 0.0
        ov0_pct: 0.2752
        ts0_s: 100.4
        tr0_s: 47.8
        ov1_pct: 9.254
        ts1_s: 139.2
        tr1_s: 13.1
        dev0_pct: 1.562
        dev1_pct: 3.516
        steady_dev_pct: 0.3906
        unsettled_steps: 0.0
        worst_settle_s: 139.6
        tripped: 0.0
        unmodelled: 0.0
        iae_target: 81.86
        rec0_s: 117.3
        loaddev0_pct: 3.507
        steady_pct: 0.3418
        cycle_pct: 0.293
      tank-0.85-35-4:
        iae: 68.26
        ise: 61.68
        tv_per_s: 0.1124
        clamp_s: 0.0
        at_max_s: 0.0
        initial_at_max_s: 0.0
        ov0_pct: 0.1642
        ts0_s: 91.4
        tr0_s: 47.5
        ov1_pct: 0.4449
        ts1_s: 87.3
        tr1_s: 33.9
        dev0_pct: 1.758
        dev1_pct: 3.223
        steady_dev_pct: 0.1953
        unsettled_steps: 0.0
        worst_settle_s: 92.4
        tripped: 0.0
        unmodelled: 0.0
        iae_target: 68.26
        rec0_s: 80.3
        loaddev0_pct: 3.143
        steady_pct: 0.09558
        cycle_pct: 0.1465
  tsmc:
    tool: tankctl tune
    tankctl: 0.1.0
    git_commit: 55d0f2bfd09c628e6e412382a51b74b4d60143fa
    date_utc: '2026-12-17T11:04:38Z'
    command: tankctl tune --controller tsmc --profile paper-load --plants eq29:3,eq31,torricelli --seeds
      1 --budget 96 --seed 1 --popsize 12 --gains tuned-robust
    hand_edit: omega 9.262 -> 13.89 after the search (the paper protocol showed a 0.83 % half
      peak-to-peak cycle on Eq 29 with 9.262; 0.49 % with 13.89); metrics below are before this edit
    controller: tsmc
    profile: paper-load
    plants:
    - eq29
    - eq31
    - torricelli
    plant_weights:
    - 3.0
    - 1.0
    - 1.0
    seeds:
    - 1
    rig: sim
    noise_rms_v: 0.002
    period_s: 0.1
    budget: 96
    seed: 1
    popsize: 12
    optimizer: CMA-ES (cma), log10 space, bounds beta 0.001..2, w 0.0001..5, omega 0.001..10, eps 0.0001..1,
      derivative_tau_s 0.1..30
    evaluations: 96
    generations: 8
    start:
      beta: 0.1787
      w: 0.2898
      omega: 5.047
      eps: 0.9722
      derivative_tau_s: 9.282
    objective:
      formula: mean over seeds, weighted mean over plants, of IAE_target/iae_ref + overshoot*sum(overshoot/overshoot_ref)
        + settle*sum(settling/settle_ref) + load*sum(recovery/load_ref) + tv*TV/tv_ref + steady*max(0,
        steady - limit)/limit + cycle*max(0, cycle - limit)/limit + clamp*t_clamp/T + fault*tripped (docs/control.md)
      weights:
        iae_ref: 43.0
        overshoot: 1.0
        overshoot_ref_pct: 5.0
        settle: 0.5
        settle_ref_s: 60.0
        load: 0.5
        load_ref_s: 60.0
        tv: 0.3
        tv_ref: 0.1
        steady: 2.0
        steady_limit_pct: 0.3
        cycle: 5.0
        cycle_limit_pct: 0.3
        clamp: 0.0
        fault: 10.0
      value: 34.82120052123717
      start_value: 42.00671438577274
      paper_value: 154.92482970398675
    metrics:
      eq29:
        iae: 79.17
        ise: 71.78
        tv_per_s: 0.3219
        clamp_s: 34.2
        at_max_s: 34.2
        initial_at_max_s: 0.0
        ov0_pct: 6.357
        ts0_s: 79.6
        tr0_s: 31.4
        ov1_pct: 13.62
        ts1_s: 198.7
        tr1_s: 15.8
        dev0_pct: 1.953
        dev1_pct: 0.7812
        steady_dev_pct: 0.8398
        unsettled_steps: 0.0
        worst_settle_s: 594.3
        tripped: 0.0
        unmodelled: 0.0
        iae_target: 79.17
        rec0_s: 299.9
        loaddev0_pct: 0.7457
        steady_pct: 0.579
        cycle_pct: 0.1465
      eq31:
        iae: 105.0
        ise: 65.97
        tv_per_s: 0.205
        clamp_s: 26.3
        at_max_s: 26.3
        initial_at_max_s: 0.0
        ov0_pct: 12.82
        ts0_s: 100.7
        tr0_s: 27.2
        ov1_pct: 36.59
        ts1_s: null
        tr1_s: 9.2
        dev0_pct: 2.637
        dev1_pct: 1.465
        steady_dev_pct: 1.465
        unsettled_steps: 1.0
        worst_settle_s: 586.2
        tripped: 0.0
        unmodelled: 0.0
        iae_target: 105.0
        rec0_s: 250.7
        loaddev0_pct: 1.394
        steady_pct: 1.394
        cycle_pct: 0.1465
      torricelli:
        iae: 144.5
        ise: 83.35
        tv_per_s: 0.1606
        clamp_s: 30.2
        at_max_s: 30.2
        initial_at_max_s: 0.0
        ov0_pct: 15.5
        ts0_s: 597.3
        tr0_s: 27.2
        ov1_pct: 48.12
        ts1_s: null
        tr1_s: 11.8
        dev0_pct: 3.613
        dev1_pct: 3.809
        steady_dev_pct: 3.418
        unsettled_steps: 1.0
        worst_settle_s: 597.3
        tripped: 0.0
        unmodelled: 0.0
        iae_target: 144.5
        rec0_s: null
        loaddev0_pct: 3.693
        steady_pct: 2.947
        cycle_pct: 2.539
  smc:
    tool: tankctl tune
    tankctl: 0.1.0
    git_commit: 905fc22f61b85df7af2e8c87785d9f9ddfddf4b0
    date_utc: '2026-12-13T11:39:03Z'
    command: tankctl tune --controller smc --profile paper --plants eq29,eq31,torricelli --seeds 1 --budget
      3200 --seed 1 --popsize 64 --gains tuned-robust
    controller: smc
    profile: paper
    plants:
    - eq29
    - eq31
    - torricelli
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
      gamma: 0.2893
      rho: 0.1251
      phi: 0.4011
      derivative_tau_s: 29.43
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
      value: 9.743447431632289
      start_value: 30.469526757237883
      paper_value: 62.4944628875969
    metrics:
      eq29:
        iae: 50.62
        ise: 54.35
        tv_per_s: 0.1657
        clamp_s: 42.1
        at_max_s: 42.1
        initial_at_max_s: 27.9
        ov0_pct: 0.3418
        ts0_s: 78.0
        tr0_s: 26.7
        ov1_pct: 0.9709
        ts1_s: 76.6
        tr1_s: 15.5
        dev0_pct: 1.27
        steady_dev_pct: 0.1953
        unsettled_steps: 0.0
        worst_settle_s: 78.0
        tripped: 0.0
        unmodelled: 0.0
      eq31:
        iae: 128.5
        ise: 55.49
        tv_per_s: 0.1543
        clamp_s: 32.5
        at_max_s: 32.5
        initial_at_max_s: 24.6
        ov0_pct: 4.98
        ts0_s: null
        tr0_s: 23.7
        ov1_pct: 29.76
        ts1_s: null
        tr1_s: 8.1
        dev0_pct: 3.613
        steady_dev_pct: 2.441
        unsettled_steps: 2.0
        worst_settle_s: 600.0
        tripped: 0.0
        unmodelled: 0.0
      torricelli:
        iae: 72.8
        ise: 55.63
        tv_per_s: 0.1712
        clamp_s: 36.8
        at_max_s: 36.8
        initial_at_max_s: 23.9
        ov0_pct: 2.539
        ts0_s: 171.7
        tr0_s: 19.8
        ov1_pct: 25.93
        ts1_s: null
        tr1_s: 9.2
        dev0_pct: 2.148
        steady_dev_pct: 0.9766
        unsettled_steps: 1.0
        worst_settle_s: 200.0
        tripped: 0.0
        unmodelled: 0.0
  pid:
    tool: tankctl tune
    tankctl: 0.1.0
    git_commit: 905fc22f61b85df7af2e8c87785d9f9ddfddf4b0
    date_utc: '2026-12-13T11:42:11Z'
    command: tankctl tune --controller pid --profile paper --plants eq29,eq31,torricelli --seeds 1 --budget
      3200 --seed 1 --popsize 64 --gains tuned-robust
    controller: pid
    profile: paper
    plants:
    - eq29
    - eq31
    - torricelli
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
      kp: 3.685
      ki: 0.1885
      kd: 0.0001016
      derivative_tau_s: 1.049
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
      value: 1.4154513444993402
      start_value: 1.4303959150411896
    metrics:
      eq29:
        iae: 52.18
        ise: 54.66
        tv_per_s: 0.08187
        clamp_s: 13.2
        at_max_s: 13.2
        initial_at_max_s: 10.2
        ov0_pct: 5.225
        ts0_s: 82.2
        tr0_s: 27.8
        ov1_pct: 12.62
        ts1_s: 73.9
        tr1_s: 16.8
        dev0_pct: 1.27
        steady_dev_pct: 0.1953
        unsettled_steps: 0.0
        worst_settle_s: 82.2
        tripped: 0.0
        unmodelled: 0.0
      eq31:
        iae: 50.3
        ise: 48.23
        tv_per_s: 0.08329
        clamp_s: 9.2
        at_max_s: 9.2
        initial_at_max_s: 8.9
        ov0_pct: 8.643
        ts0_s: 82.8
        tr0_s: 24.9
        ov1_pct: 19.42
        ts1_s: 99.1
        tr1_s: 14.7
        dev0_pct: 1.27
        steady_dev_pct: 0.1953
        unsettled_steps: 0.0
        worst_settle_s: 99.1
        tripped: 0.0
        unmodelled: 0.0
      torricelli:
        iae: 46.66
        ise: 54.08
        tv_per_s: 0.08109
        clamp_s: 16.8
        at_max_s: 16.8
        initial_at_max_s: 10.7
        ov0_pct: 0.5859
        ts0_s: 39.9
        tr0_s: 22.6
        ov1_pct: 18.45
        ts1_s: 58.6
        tr1_s: 9.1
        dev0_pct: 1.367
        steady_dev_pct: 0.1562
        unsettled_steps: 0.0
        worst_settle_s: 58.6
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
  h1: 2.359e-07
  h2: 0.01447
  h3: 0.0002178
  h4: 4.362e-05
  k: 0.2378
  omega: 6.408
  derivative_tau_s: 4.0
  setpoint_weight: 0.5019
  tracking_s: 0.2565
  model_weight_a: 0.02513
  model_weight_b: 0.002712
  feedforward_weight: 0.0
  setpoint_tau_s: 0.0
tsmc:
  p: 3
  q: 1
  beta: 0.09779
  w: 0.979
  omega: 13.89
  eps: 0.362
  derivative_tau_s: 16.68
smc:
  gamma: 0.1822
  rho: 0.06565
  phi: 0.3264
  derivative_tau_s: 30.0
pid:
  kp: 3.362
  ki: 0.211
  kd: 0.0002502
  derivative_tau_s: 1.167
  tracking_s: 0.0
smcr:
  gain: 0.64
  tau_s: 35.0
  dead_time_s: 4.0
