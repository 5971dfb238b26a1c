"""The imagination: silhouettes of every shape, their descriptors, outputs and errors."""

import cv2
import numpy as np
import pyarrow.parquet as pq
import pytest

from icub_aff_sim import imagination
from icub_aff_sim.errors import ConfigError, UnknownNameError
from icub_aff_sim.imagination import Imaginer, imagine, view_plan
from icub_aff_sim.postures import ARM_HOME_DEG

SHAPES = ["straight", "arched", "bent", "stick", "rake", "hook", "pear", "ylego"]


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    out = tmp_path_factory.mktemp("imagination")
    summary = imagine(SHAPES, 12, out, seed=0, progress=False)
    return out, summary


def test_writes_96_silhouettes_tables_and_contact_sheet(run):
    out, summary = run
    assert summary.failures == []
    pngs = sorted(out.glob("*/*.png"))
    assert len(pngs) == 96
    mask = cv2.imread(str(out / "bent" / "007.png"), cv2.IMREAD_GRAYSCALE)
    assert mask.shape == (240, 320) and set(np.unique(mask)) == {0, 255}
    table = pq.read_table(out / "views.parquet")
    assert table.num_rows == 96
    assert table.column_names[:3] == ["shape", "view", "convexity"]
    assert (out / "views.csv").read_text().count("\n") == 97
    sheet = cv2.imread(str(out / "contact_sheet.png"))
    assert sheet.shape[0] > 8 * 90  # one row per shape


def test_descriptors_show_the_pattern_of_the_real_robot(run):
    out, _ = run
    df = pq.read_table(out / "views.parquet").to_pandas()
    mean = df.groupby("shape").mean(numeric_only=True)
    ecc, conv, comp = mean["eccentricity"], mean["convexity"], mean["compactness"]
    # the straight hand is elongated and convex, arched and bent are not
    assert ecc["straight"] < min(ecc["arched"], ecc["bent"])
    assert conv["straight"] > max(conv["arched"], conv["bent"])
    # the stick is the most elongated tool
    assert ecc["stick"] < min(ecc["rake"], ecc["hook"])
    # objects are compact, manipulators are not
    manip = ["straight", "arched", "bent", "stick", "rake", "hook"]
    assert min(comp["pear"], comp["ylego"]) > comp[manip].max()
    # the pear seen from above is round
    assert ecc["pear"] > 0.9


def test_same_seed_same_views_other_seed_other_order():
    a = view_plan("straight", 25, seed=3)
    assert a == view_plan("straight", 25, seed=3)
    assert a[0].arm_deg == tuple(float(v) for v in ARM_HOME_DEG)
    assert len({v.arm_deg for v in a}) == 25  # 21 single-joint poses, then mixed ones
    assert [v.arm_deg for v in view_plan("straight", 21, seed=4)] != [v.arm_deg for v in a[:21]]
    objs = view_plan("pear", 5, seed=3)
    assert len({round(v.object_yaw, 6) for v in objs}) == 5


def test_identical_masks_for_identical_seeds(tmp_path):
    one = imagine(["hook"], 3, tmp_path / "a", seed=1, progress=False)
    two = imagine(["hook"], 3, tmp_path / "b", seed=1, progress=False)
    assert one.rows == two.rows
    for i in range(3):
        assert (tmp_path / "a" / "hook" / f"{i:03d}.png").read_bytes() == (
            tmp_path / "b" / "hook" / f"{i:03d}.png"
        ).read_bytes()


def test_a_clipped_view_is_reported_not_described(tmp_path, monkeypatch):
    monkeypatch.setattr(imagination, "FILL", 4.0)  # camera so close the stick overflows
    summary = imagine(["stick"], 2, tmp_path, progress=False)
    assert summary.rows == []
    assert [f[2] for f in summary.failures] == ["silhouette clipped by the image border"] * 2
    assert "clipped" in (tmp_path / "view_errors.csv").read_text()


def test_bad_requests_are_refused():
    with pytest.raises(UnknownNameError, match="known shapes: straight, arched"):
        Imaginer("spoon")
    with pytest.raises(ConfigError, match="at least 1"):
        view_plan("pear", 0, seed=0)
