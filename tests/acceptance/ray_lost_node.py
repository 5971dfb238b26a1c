"""Ray that survives a lost node: a real two-node cluster on this machine, one node removed
mid-campaign.

A Ray cluster (``ray.cluster_utils.Cluster``) with a CPU-less head and two one-CPU
worker nodes (so the two actors land on different nodes) runs
``icub-aff-sim collect --executor ray --workers 2`` with ``RAY_ADDRESS`` set to it;
once a few part files are written, the second worker node is removed (its raylet and
its actor die). With ``--add-back`` a fresh node joins a few seconds later, where the
replacement actor is placed. The campaign must finish (exit 0) with every trial exactly
once, and prints how long it took and how many trials the lost batch cost.

The whole thing runs inside a network namespace with only loopback (``unshare -n``,
then ``ip link set lo up``): the script re-executes itself there, so Ray's traffic
stays on 127.0.0.1 (tests/loopback.py says why). Needs root for unshare. Minutes on a
busy 2-core machine (``--repetitions 1``: 48 trials). Run by
tests/acceptance/test_ray_lost_node.py (``pytest -m slow``), or by hand:

    python tests/acceptance/ray_lost_node.py [--repetitions 2] [--add-back]
"""

from __future__ import annotations

import argparse
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
CONFIG = """
[experiment]
name = "ray-lost-node"
seed = 11
[campaign]
manipulators = ["straight", "arched", "bent", "stick", "rake", "hook"]
objects = ["pear", "ylego"]
actions = ["tapFromRight", "tapFromLeft", "draw", "push"]
repetitions = {repetitions}
"""
MARK = "ICUB_AFF_SIM_IN_LOOPBACK_NETNS"


def _in_namespace(argv: list[str]) -> int:
    env = dict(os.environ, **{MARK: "1"})
    env.pop("RAY_ADDRESS", None)
    cmd = ["unshare", "-n", "bash", "-c", 'ip link set lo up && exec "$@"', "bash",
           sys.executable, __file__, *argv]
    return subprocess.call(cmd, env=env)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repetitions", type=int, default=2, help="per cell (48 cells)")
    parser.add_argument("--parts-before-removal", type=int, default=3,
                        help="remove the node once this many part files (4 trials each) exist")
    parser.add_argument("--add-back", action="store_true", help="add a fresh node 5 s later")
    parser.add_argument("--keep", action="store_true", help="keep the run directory")
    args = parser.parse_args(argv)
    if os.environ.get(MARK) != "1":
        return _in_namespace(sys.argv[1:] if argv is None else argv)

    import pyarrow as pa  # noqa: F401 (fail early if the venv is wrong)
    from ray.cluster_utils import Cluster

    sys.path.insert(0, str(ROOT / "src"))
    from icub_aff_sim.storage.rundir import RunDir

    work = Path(tempfile.mkdtemp(prefix="ray-lost-node-"))
    cfg = work / "c.toml"
    cfg.write_text(CONFIG.format(repetitions=args.repetitions))
    total = 48 * args.repetitions
    run = RunDir(work / "run")
    cluster = Cluster(initialize_head=True, head_node_args={"num_cpus": 0})
    try:
        nodes = [cluster.add_node(num_cpus=1) for _ in range(2)]
        cluster.wait_for_nodes()
        print(f"cluster at {cluster.address}: head (0 CPUs) + 2 worker nodes (1 CPU each)")
        env = dict(os.environ, RAY_ADDRESS=cluster.address, ICUB_AFF_SIM_FLUSH_EVERY="4",
                   PYTHONPATH=str(ROOT / "src"), MUJOCO_GL="egl")
        env.pop(MARK)
        cmd = [sys.executable, "-m", "icub_aff_sim.cli", "collect", "--config", str(cfg), "--out",
               str(run.root), "--executor", "ray", "--workers", "2", "--quiet"]
        start = time.perf_counter()
        proc = subprocess.Popen(cmd, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                                text=True)
        while proc.poll() is None and len(run.trial_parts()) < args.parts_before_removal:
            time.sleep(0.2)
        if proc.poll() is not None:
            print(f"collect ended before the removal: exit {proc.returncode}\n{proc.stderr.read()}")
            return 1
        before = RunDir(run.root).trials().num_rows
        cluster.remove_node(nodes[1], allow_graceful=False)
        removed_at = time.perf_counter() - start
        print(f"removed worker node 2 at {removed_at:.1f} s, {before} of {total} trials written")
        if args.add_back:
            time.sleep(5)
            cluster.add_node(num_cpus=1)
            print(f"added a fresh worker node at {time.perf_counter() - start:.1f} s")
        out, err = proc.communicate(timeout=1800)
        seconds = time.perf_counter() - start
        ids = RunDir(run.root).trials().column("trial_id").to_pylist()
        ok = proc.returncode == 0 and len(ids) == len(set(ids)) == total
        print(f"collect exit {proc.returncode} after {seconds:.1f} s: {len(ids)} rows, "
              f"{len(set(ids))} unique trial ids of {total}")
        print(out.strip())
        if err.strip():
            print("stderr:", err.strip()[-3000:])
        print("PASS" if ok else "FAIL")
        return 0 if ok else 1
    finally:
        cluster.shutdown()
        if not args.keep:
            shutil.rmtree(work, ignore_errors=True)


if __name__ == "__main__":
    sys.exit(main())
