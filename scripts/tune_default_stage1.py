import sys, time, json, numpy as np, dataclasses
from tankctl.config import load_gains, load_profile, load_rig, NtsmcGains
from tankctl.batch.tune import Study, Weights, tune, space_for
from tankctl.batch.plantset import parse_weighted_plants

budget = int(sys.argv[1])
pop = int(sys.argv[2])
plants_text = sys.argv[3]
start = json.loads(sys.argv[4])
sigma = float(sys.argv[5])
prof, _ = load_profile("paper-load")
rig, _ = load_rig("sim")
base, _ = load_gains("tuned-robust")
base = dataclasses.replace(base, ntsmc=dataclasses.replace(NtsmcGains(), **start))
wp = parse_weighted_plants(plants_text)
study = Study(
    "ntsmc", base, [(n, p) for n, p, _ in wp], [1], rig, prof, 0.1, Weights(), [w for *_, w in wp]
)
t0 = time.time()


def prog(n, b):
    print(f"{time.time() - t0:6.0f}s {n} {b:.4f}", flush=True)


r = tune(study, budget=budget, seed=1, popsize=pop, progress=prog, sigma0=sigma)
print("RESULT", json.dumps(r.values), flush=True)
g = study.gain_set(r.values)
c, m = study.evaluate([g])
for i, (n, _) in enumerate(study.plants):
    print(
        n,
        {
            k: round(float(v[i, 0, 0]), 3)
            for k, v in m.items()
            if k
            in (
                "iae_target",
                "ov0_pct",
                "ov1_pct",
                "ts0_s",
                "ts1_s",
                "rec0_s",
                "tv_per_s",
                "steady_pct",
                "cycle_pct",
            )
        },
    )
