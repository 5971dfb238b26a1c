"""Affordance-v0 throughput: episodes per second without images against ``collect``'s
trials per second on one worker, side by side in one run.

The same trials both ways: a campaign of the paper's manipulators on the pear and the
lego, every action, ``--repetitions`` each, collected with ``run_campaign(workers=1)``
into a scratch run, then every one of its trials reset with ``{"run", "trial_id"}`` and
stepped in one Affordance-v0 (its descriptors from a 1-view imagination of the shapes,
rendered before the timing; each builds its scenes, as collect does). The two alternate ``--rounds`` times and the fastest of each
is kept (the machine is shared). Prints both rates and the ratio env / collect (aim >= 0.9).

Run: ``python benchmarks/envs_throughput.py [--repetitions N] [--rounds N]`` with the
pinned numerics (``eval "$(icub-aff-sim numerics --env)"``). About 1 min a round at 1
repetition (48 trials each way).
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

ACTIONS = ("tapFromRight", "tapFromLeft", "draw", "push")
MANIPULATORS = ("straight", "arched", "bent", "stick", "rake", "hook")


def config_text(repetitions: int) -> str:
    names = ", ".join(f'"{m}"' for m in MANIPULATORS)
    actions = ", ".join(f'"{a}"' for a in ACTIONS)
    return (f'[experiment]\nname = "envs-throughput"\nseed = 1\n[campaign]\n'
            f'manipulators = [{names}]\nobjects = ["pear", "ylego"]\nactions = [{actions}]\n'
            f"repetitions = {repetitions}\n")


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--repetitions", type=int, default=1, help="per cell (default 1)")
    parser.add_argument("--rounds", type=int, default=2, help="collect/env pairs (default 2)")
    args = parser.parse_args()
    if args.repetitions < 1 or args.rounds < 1:
        parser.error("--repetitions and --rounds must be at least 1")
    import gymnasium as gym

    import icub_aff_sim.envs  # noqa: F401 (registers the ids)
    from icub_aff_sim.config import parse_config
    from icub_aff_sim.envs.trials import ACTIONS as ENV_ACTIONS
    from icub_aff_sim.pipeline.campaign import run_campaign
    from icub_aff_sim.storage.tables import read_trials

    config = parse_config(config_text(args.repetitions))
    labels = [a.label for a in ENV_ACTIONS]
    collect, env_rates = [], []
    with tempfile.TemporaryDirectory() as tmp:
        env = gym.make("icub_aff_sim/Affordance-v0")
        for r in range(args.rounds):
            run = Path(tmp) / f"run-{r}"
            summary = run_campaign(config, run, workers=1, progress=False)
            collect.append(summary.ran / summary.seconds)
            trials = read_trials(run).to_pylist()
            if r == 0:  # the descriptors rendered before the timing (scenes are built in
                # both timings: collect builds its own, the env one per run it is given)
                for row in trials:
                    kind = env.unwrapped.trials.catalog.manipulator(row["manipulator"]).kind
                    env.unwrapped.shapes.of(row["manipulator"], 0)
                    env.unwrapped.shapes.of(row["object"], 0, kind)
            start = time.perf_counter()
            for row in trials:
                env.reset(options={"run": str(run), "trial_id": row["trial_id"]})
                info = env.step({"action": labels.index(row["action"])})[4]
                assert info["row"]["final_x"] == row["final_x"] or row["status"] != "ok"
            env_rates.append(len(trials) / (time.perf_counter() - start))
        env.close()
    c, e = max(collect), max(env_rates)
    print(f"{len(trials)} trials, fastest of {args.rounds}: collect {c:.2f} trials/s, "
          f"Affordance-v0 {e:.2f} episodes/s; env / collect {e / c:.2f} (aim >= 0.9)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
