"""Paired flights of one planner option on the zone encounters of a campaign seed.

Draws encounters ``LO``..``HI``-1 of ``SEED`` from the default encounter model, skips those
without no-fly zones (the option ``zones_ahead_only`` cannot change a flight without them),
and flies each of the rest in the kinematic loop with the campaign's planner seed, once with
``PlannerConfig.zones_ahead_only`` off ("0") and once on ("1"); one JSON line per encounter,
in index order, flushed as it is written:

    NPY_DISABLE_CPU_FEATURES="X86_V4 AVX512_ICL AVX512_SPR" OPENBLAS_NUM_THREADS=1 \\
        python docs/experiments/paired_zone_encounters.py 5 0 4000 OUT.jsonl

(the numerics setting is the campaign workers'). Gave
``zones-ahead-seed5-zone-encounters-0-3999.jsonl.gz``; see the main README.
"""

import json
import os
import sys
import tempfile
from dataclasses import replace
from multiprocessing import Pool


def job(args):
    seed, index = args
    from companion.campaign.runner import run_seed
    from companion.planning.planner import PlannerConfig
    from companion.sim.kinematic import run_scenario, scenario_limits
    from mission.encounter_model import default_model_path, load_model
    from mission.encounters import draw_encounter
    from mission.scenario import load_scenario

    e = draw_encounter(load_model(default_model_path()), seed, index)
    if not e.scenario.get("no_fly_zones"):
        return None
    with tempfile.TemporaryDirectory() as d:
        path = os.path.join(d, f"{e.id}.yaml")
        with open(path, "w") as fh:
            fh.write(e.yaml())
        sc = load_scenario(path)
    out = dict(seed=seed, index=index, cls=e.cls, zones=len(e.scenario["no_fly_zones"]))
    for flag in (False, True):
        cfg = replace(PlannerConfig(limits=scenario_limits(sc)), zones_ahead_only=flag)
        s = run_scenario(sc, arm="swerve", seed=run_seed(seed, index), config=cfg).summary
        out[str(int(flag))] = dict(
            minsep=round(s["min_separation_m"], 2),
            los=s["losses_of_separation"],
            inc=s["nfz_incursions"],
            done=s["mission_complete"],
            length=round(s["flown_length_m"], 1),
        )
    return out


if __name__ == "__main__":
    seed, lo, hi, out_path = int(sys.argv[1]), int(sys.argv[2]), int(sys.argv[3]), sys.argv[4]
    with Pool(2) as pool, open(out_path, "a") as fh:
        for row in pool.imap(job, [(seed, i) for i in range(lo, hi)], chunksize=4):
            if row is not None:
                fh.write(json.dumps(row) + "\n")
                fh.flush()
