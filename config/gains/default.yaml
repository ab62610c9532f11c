# Gain set 'default': the run default: NTSMC behind a reference model of Eq 29 (gain adapted at each step), tuned to the specification, robust over the 44-plant grid (docs/control.md); 'paper' reproduces Table 1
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
description: "the run default: NTSMC behind a reference model of Eq 29 (gain adapted at each step), tuned to the specification, robust over the 44-plant grid (docs/control.md); 'paper' reproduces Table 1"
provenance:
  ntsmc:
    tool: 'scripts/tune_default.py (the specification as the cost: tankctl.batch.tune objective on the
      nominal plant + hinges)'
    tankctl: 0.1.0
    git_commit: 21dce709c6453152b6a904a9519e7939455e907b
    date_utc: '2026-12-17T13:43:32Z'
    command: python scripts/tune_default.py --start reference --plants fopdt-0.64-35-4,fopdt-0.85-25-8,tank-0.64-35-8,tank-0.85-35-4,fopdt-0.64-50-8,fopdt-0.85-35-2,fopdt-0.85-50-8
      --budget 400 --popsize 16 --sigma 0.03 --seed 1 -o /work/scratch/default2.yaml
    hand_edit: after the search, the reference model's gain adaptation switched on (reference_gain_range
      1 -> 1.5, added after the search), then reference_lag_s 18.05 -> 12 s and reference_weight 0.9226
      -> 1 (the adaptation removes the high-gain corners' overshoot the search had bought with them);
      Eq 29 paper protocol IAE 52.2 -> 48.8 V s, grid max overshoot 21.7 -> 20.0 %, 0 limit cycles
      (docs/control.md); the metrics below are the search's, before this edit
    controller: ntsmc
    profile: paper-load
    plants:
    - fopdt-0.64-35-4
    - fopdt-0.85-25-8
    - tank-0.64-35-8
    - tank-0.85-35-4
    - fopdt-0.64-50-8
    - fopdt-0.85-35-2
    - fopdt-0.85-50-8
    plant_weights:
    - 1.0
    - 1.0
    - 1.0
    - 1.0
    - 1.0
    - 1.0
    - 1.0
    seeds:
    - 1
    rig: sim
    period_s: 0.1
    budget: 400
    seed: 1
    popsize: 16
    optimizer: CMA-ES (cma), log10 space, bounds h1 1e-07..10, h2 0.0001..10, h3 1e-05..10, h4 1e-05..10,
      k 0.0001..5, omega 0.001..10, tracking_s 0.1..300, model_weight_a 0.001..1, model_weight_b 0.001..1,
      derivative_tau_s 0.1..30, reference_lag_s 0.1..60, reference_headroom_v 0.001..3, reference_weight
      0.05..1, level_tau_s 0.05..10
    evaluations: 400
    generations: 25
    start:
      h1: 1.0e-07
      h2: 0.016
      h3: 1.0e-05
      h4: 1.0e-05
      k: 0.1
      omega: 1.6
      tracking_s: 5.0
      model_weight_a: 0.0016
      model_weight_b: 0.001
      reference_lag_s: 20.0
      reference_headroom_v: 0.001
      reference_weight: 1.0
      level_tau_s: 0.3
      derivative_tau_s: 2.0
    objective:
      formula: the tankctl.batch.tune objective on the nominal plant (docs/control.md) + 10*max(0, x/limit
        - 1) on it for iae_target 52, ov0_pct 4.5, ov1_pct 4.5, ts0_s 55, ts1_s 55, rec0_s 55, tv_per_s
        0.095 and 10*max(0, overshoot/22 % - 1) per step, 10*max(0, cycle/0.4 % - 1) on the others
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
      value: 3.5870716662469198
      start_value: 7.663285774632428
    metrics:
      fopdt-0.64-35-4:
        iae: 54.94
        ise: 57.23
        tv_per_s: 0.08485
        clamp_s: 0.0
        at_max_s: 0.0
        initial_at_max_s: 0.0
        ov0_pct: 0.3196
        ts0_s: 54.3
        tr0_s: 31.8
        ov1_pct: 0.6229
        ts1_s: 49.2
        tr1_s: 26.7
        dev0_pct: 1.27
        dev1_pct: 1.465
        steady_dev_pct: 0.1953
        unsettled_steps: 0.0
        worst_settle_s: 54.8
        tripped: 0.0
        unmodelled: 0.0
        iae_target: 54.94
        rec0_s: 52.5
        loaddev0_pct: 1.367
        steady_pct: 0.02489
        cycle_pct: 0.1465
      fopdt-0.85-25-8:
        iae: 59.39
        ise: 59.07
        tv_per_s: 0.08968
        clamp_s: 4.1
        at_max_s: 4.1
        initial_at_max_s: 0.0
        ov0_pct: 0.253
        ts0_s: 75.3
        tr0_s: 46.1
        ov1_pct: 21.71
        ts1_s: 68.5
        tr1_s: 7.0
        dev0_pct: 1.855
        dev1_pct: 2.734
        steady_dev_pct: 0.1953
        unsettled_steps: 0.0
        worst_settle_s: 75.8
        tripped: 0.0
        unmodelled: 0.0
        iae_target: 59.39
        rec0_s: 60.2
        loaddev0_pct: 2.637
        steady_pct: 0.03255
        cycle_pct: 0.09766
      tank-0.64-35-8:
        iae: 70.98
        ise: 76.4
        tv_per_s: 0.08482
        clamp_s: 16.5
        at_max_s: 16.5
        initial_at_max_s: 0.0
        ov0_pct: 0.5637
        ts0_s: 68.3
        tr0_s: 36.2
        ov1_pct: 12.9
        ts1_s: 75.8
        tr1_s: 8.7
        dev0_pct: 2.051
        dev1_pct: 3.223
        steady_dev_pct: 0.1953
        unsettled_steps: 0.0
        worst_settle_s: 76.5
        tripped: 0.0
        unmodelled: 0.0
        iae_target: 70.98
        rec0_s: 60.4
        loaddev0_pct: 3.196
        steady_pct: 0.0517
        cycle_pct: 0.09766
      tank-0.85-35-4:
        iae: 56.8
        ise: 54.41
        tv_per_s: 0.09014
        clamp_s: 3.2
        at_max_s: 3.2
        initial_at_max_s: 0.0
        ov0_pct: 0.4306
        ts0_s: 69.5
        tr0_s: 40.9
        ov1_pct: 16.91
        ts1_s: 68.2
        tr1_s: 6.0
        dev0_pct: 2.051
        dev1_pct: 2.832
        steady_dev_pct: 0.1953
        unsettled_steps: 0.0
        worst_settle_s: 70.3
        tripped: 0.0
        unmodelled: 0.0
        iae_target: 56.8
        rec0_s: 62.0
        loaddev0_pct: 2.752
        steady_pct: 0.03255
        cycle_pct: 0.09766
      fopdt-0.64-50-8:
        iae: 86.02
        ise: 89.43
        tv_per_s: 0.08377
        clamp_s: 31.7
        at_max_s: 31.7
        initial_at_max_s: 0.0
        ov0_pct: 8.554
        ts0_s: 147.9
        tr0_s: 38.4
        ov1_pct: 9.966
        ts1_s: 139.2
        tr1_s: 27.9
        dev0_pct: 1.367
        dev1_pct: 1.562
        steady_dev_pct: 0.3906
        unsettled_steps: 0.0
        worst_settle_s: 149.5
        tripped: 0.0
        unmodelled: 0.0
        iae_target: 86.02
        rec0_s: 108.3
        loaddev0_pct: 1.509
        steady_pct: 0.2777
        cycle_pct: 0.293
      fopdt-0.85-35-2:
        iae: 50.69
        ise: 46.35
        tv_per_s: 0.08734
        clamp_s: 0.0
        at_max_s: 0.0
        initial_at_max_s: 0.0
        ov0_pct: 0.2308
        ts0_s: 68.2
        tr0_s: 34.8
        ov1_pct: 0.5339
        ts1_s: 64.9
        tr1_s: 27.5
        dev0_pct: 1.27
        dev1_pct: 1.465
        steady_dev_pct: 0.1953
        unsettled_steps: 0.0
        worst_settle_s: 70.3
        tripped: 0.0
        unmodelled: 0.0
        iae_target: 50.69
        rec0_s: 49.5
        loaddev0_pct: 1.385
        steady_pct: 0.02681
        cycle_pct: 0.09766
      fopdt-0.85-50-8:
        iae: 66.68
        ise: 73.86
        tv_per_s: 0.08585
        clamp_s: 6.9
        at_max_s: 6.9
        initial_at_max_s: 0.0
        ov0_pct: 4.759
        ts0_s: 76.7
        tr0_s: 26.9
        ov1_pct: 10.68
        ts1_s: 105.1
        tr1_s: 14.9
        dev0_pct: 1.367
        dev1_pct: 1.855
        steady_dev_pct: 0.293
        unsettled_steps: 0.0
        worst_settle_s: 104.7
        tripped: 0.0
        unmodelled: 0.0
        iae_target: 66.68
        rec0_s: 93.7
        loaddev0_pct: 1.802
        steady_pct: 0.2728
        cycle_pct: 0.1953
  tsmc:
    tool: tankctl tune
    tankctl: 0.1.0
    git_commit: 55d0f2bfd09c628e6e412382a51b74b4d60143fa
    date_utc: '2026-12-17T11:04:38Z'
    command: tankctl tune --controller tsmc --profile paper-load --plants eq29:3,eq31,torricelli --seeds
      1 --budget 96 --seed 1 --popsize 12 --gains tuned-robust
    hand_edit: omega 9.262 -> 13.89 after the search (the paper protocol showed a 0.83 % half peak-to-peak
      cycle on Eq 29 with 9.262; 0.49 % with 13.89); metrics below are before this edit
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
  h1: 1.002e-07
  h2: 0.01663
  h3: 1.149e-05
  h4: 1.085e-05
  k: 0.06717
  omega: 0.9638
  derivative_tau_s: 0.8499
  setpoint_weight: 1.0
  tracking_s: 1.736
  model_weight_a: 0.007444
  model_weight_b: 0.001126
  feedforward_weight: 0.0
  setpoint_tau_s: 0.0
  reference_gain: 0.64
  reference_tau_s: 35.0
  reference_dead_time_s: 4.0
  reference_lag_s: 12.0
  reference_headroom_v: 0.001054
  level_tau_s: 0.4524
  reference_weight: 1.0
  reference_gain_range: 1.5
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
