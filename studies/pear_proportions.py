"""The pear's proportions against the real robot's pear views.

For each (widest radius, length, neck) of the pear's profile, renders the lying pear's
views (12 per seed, the imagination's plan) and compares them with the real run's
pear views: the aspect ratio of each silhouette (minor over major axis of its second
moments, from nu20, nu11, nu02) by a two-sample KS test, and the five descriptor means
in published sds (section 4 of docs/reference.md). With ``--transfer RUN``, also the sim-hand-
trained network's accuracy on the real robot's tool rows (``transfer``'s hand -> tool)
when RUN's views of the pear are replaced by these (the first seed's: 2017, the
paper's, by default): a copy of RUN's trials with the new views, so it measures the
views alone (the pear's geometry also changes its trials; only a campaign measures
both: assets/objects/README.md).

    PYTHONPATH=src MUJOCO_GL=egl python studies/pear_proportions.py REAL_RUN \
        --grid 0.031:0.075:0.55 0.028:0.080:0.55 ... [--seeds 2017 1 2 3 4 5] [--transfer RUN]

About 10-20 s per grid point on 2 cores (12 views rendered per seed, 6 seeds by default),
a few seconds more with ``--transfer``. Findings: docs/calibration/.
"""

from __future__ import annotations

import argparse
import dataclasses
import shutil
import tempfile
from pathlib import Path

import numpy as np
import pandas as pd
import pyarrow as pa
from scipy.stats import ks_2samp

from icub_aff_sim.learning.transfer import transfer_runs
from icub_aff_sim.models import assets, props
from icub_aff_sim.pipeline.imagine import imagine
from icub_aff_sim.storage.schema import read_views
from icub_aff_sim.storage.tables import write_views
from icub_aff_sim.vision import view_plan

DESCRIPTORS = ("convexity", "eccentricity", "compactness", "circularity", "squareness")
#: published sds of the pear's descriptors (section 4 of docs/reference.md)
PEAR_SD = (0.009, 0.100, 0.044, 0.091, 0.036)


def aspect(d: pd.DataFrame) -> np.ndarray:
    a = d.nu20 + d.nu02
    b = np.sqrt((d.nu20 - d.nu02) ** 2 + 4 * d.nu11 ** 2)
    return np.sqrt((a - b) / (a + b)).to_numpy()


def render(radius: float, length: float, neck: float, seeds: list[int]) -> pd.DataFrame:
    spec = dataclasses.replace(props.OBJECT_SPECS["pear"], size=(radius, length), neck=neck)
    tmp = Path(tempfile.mkdtemp(prefix="pear_"))
    try:
        for f in assets.objects_dir().glob("*.xml"):
            shutil.copy(f, tmp / f.name)
        (tmp / "pear.xml").write_text(props.object_xml(spec))
        orig_dir, orig_lying = assets.objects_dir, dict(view_plan.OBJECTS_LYING)
        assets.objects_dir = lambda: tmp
        view_plan.OBJECTS_LYING["pear"] = radius
        try:
            rows = []
            for seed in seeds:
                res = imagine(["pear"], seed=seed, progress=False)
                rows += [{**r, "seed": seed} for r in res.rows]
        finally:
            assets.objects_dir = orig_dir
            view_plan.OBJECTS_LYING.clear()
            view_plan.OBJECTS_LYING.update(orig_lying)
    finally:
        shutil.rmtree(tmp)
    return pd.DataFrame(rows)


def views_transfer(run: Path, real: Path, pear: pd.DataFrame) -> float:
    """hand -> tool accuracy of RUN's trials with ``pear`` as its pear views (a copy)."""
    tmp = Path(tempfile.mkdtemp(prefix="pear_run_"))
    try:
        for name in ("config.toml", "manifest.json", "trials", "views"):
            src = run / name
            (shutil.copytree if src.is_dir() else shutil.copy)(src, tmp / name)
        views = read_views(tmp / "views" / "views.parquet").to_pandas()
        views = pd.concat([views[views["shape"] != "pear"], pear[views.columns]], ignore_index=True)
        write_views(pa.Table.from_pandas(views, preserve_index=False), tmp / "views")
        return transfer_runs(tmp, real).accuracy["hand_tool"]
    finally:
        shutil.rmtree(tmp)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("real", type=Path, help="the imported real run (import-published)")
    ap.add_argument("--grid", nargs="+", required=True, help="radius:length:neck [m, m, -]")
    ap.add_argument("--seeds", nargs="+", type=int, default=[2017, 1, 2, 3, 4, 5])
    ap.add_argument("--transfer", type=Path, help="a run whose trials the views are tried on")
    args = ap.parse_args()
    real = pd.read_csv(args.real / "views" / "views.csv")
    real = real[real["shape"] == "pear"]
    ra = aspect(real)
    means = real[list(DESCRIPTORS)].mean().to_numpy()
    print(f"real: aspect q10/q50/q90 {np.quantile(ra, [.1, .5, .9]).round(2)}, "
          f"means {means.round(3)}")
    print("| width x length, neck | aspect q10 / q50 / q90 | KS p | z (5 means, all seeds) "
          "| means within, seed 2017 | means at 2017 |" + (" hand -> tool |" if args.transfer else ""))
    for g in args.grid:
        r, h, n = map(float, g.split(":"))
        d = render(r, h, n, args.seeds)
        a = aspect(d)
        z = np.abs(d[list(DESCRIPTORS)].mean().to_numpy() - means) / PEAR_SD
        d0 = d[d.seed == args.seeds[0]]
        m0 = d0[list(DESCRIPTORS)].mean().to_numpy()
        within = int((np.abs(m0 - means) / PEAR_SD <= 1).sum())
        q = np.quantile(a, [.1, .5, .9])
        extra = ""
        if args.transfer is not None:
            extra = f" {100 * views_transfer(args.transfer, args.real, d0.drop(columns='seed')):.1f} % |"
        print(f"| {2*r*100:.1f} x {h*100:.1f} cm, {n:.2f} | {q[0]:.2f} / {q[1]:.2f} / {q[2]:.2f} | "
              f"{ks_2samp(a, ra).pvalue:.3f} | {' '.join(f'{v:.1f}' for v in z)} | {within} | "
              f"{' '.join(f'{v:.3f}' for v in m0)} |{extra}", flush=True)


if __name__ == "__main__":
    main()
