"""The imagination run: every shape's published views rendered, described and written; the fidelity of those views."""

import os
import statistics
from pathlib import Path

import cv2
import numpy as np
import pyarrow.parquet as pq
import pytest

from icub_aff_sim.models import eye
from icub_aff_sim.pipeline.imagine import imagine, write_imagination
from icub_aff_sim.sim.scene import build_scene

SHAPES = ["straight", "arched", "bent", "stick", "rake", "hook", "pear", "ylego", "lemon", "wball",
          "ycup", "bball", "ocup", "orange", "plego", "sycup", "yball"]
OBJECTS_2016 = ["pear", "ylego", "lemon", "wball", "ycup", "bball", "ocup", "orange", "plego", "sycup", "yball"]
#: The 2016 tool dataset's descriptor table (../shared/datasets/tools-2016/descData.txt beside
#: the checkout, or the folder in ICUB_AFF_SIM_TOOLS_2016): the silhouette boxes of 10 views
#: of each object before its trials.
DESC_2016 = Path(os.environ.get("ICUB_AFF_SIM_TOOLS_2016") or Path(__file__).resolve().parents[2].parent
                 / "shared" / "datasets" / "tools-2016") / "descData.txt"


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    out = tmp_path_factory.mktemp("imagination")
    result = imagine(SHAPES, "published", seed=0, progress=False)
    write_imagination(result, out)
    return out, result


def test_published_views_are_rendered_and_written(run):
    out, result = run
    assert result.failures == []
    assert result.counts == {"straight": 15, "arched": 15, "bent": 13, "stick": 13, "rake": 13,
                             "hook": 13, "pear": 12, "ylego": 13, "lemon": 12, "wball": 12,
                             **dict.fromkeys(["ycup", "bball", "ocup", "orange", "plego", "sycup", "yball"], 12)}
    # all 17 shapes in well under a minute on 2 shared cores (measured: 17-20 s)
    assert result.seconds < 60
    pngs = sorted(out.glob("*/*.png"))
    assert len(pngs) == 215
    mask = cv2.imread(str(out / "bent" / "007.png"), cv2.IMREAD_GRAYSCALE)
    assert mask.shape == (240, 320) and set(np.unique(mask)) == {0, 255}
    table = pq.read_table(out / "views.parquet")
    assert table.num_rows == 215
    assert table.column_names[:3] == ["shape", "view", "convexity"]
    assert (out / "views.csv").read_text().count("\n") == 216
    sheet = cv2.imread(str(out / "contact_sheet.png"))
    assert sheet.shape[0] > 17 * 90  # one row per shape


def test_descriptors_show_the_pattern_of_the_real_robot(run):
    out, _ = run
    df = pq.read_table(out / "views.parquet").to_pandas()
    mean = df.groupby("shape").mean(numeric_only=True)
    ecc, conv, comp = mean["eccentricity"], mean["convexity"], mean["compactness"]
    # the straight hand is elongated and convex, arched and bent are not (docs/reference.md section 4)
    assert ecc["straight"] < min(ecc["arched"], ecc["bent"])
    assert conv["straight"] > max(conv["arched"], conv["bent"])
    # the stick is the most elongated, most convex tool; the rake and hook are concave
    assert ecc["stick"] < min(ecc["rake"], ecc["hook"])
    assert conv["stick"] > max(conv["rake"], conv["hook"])
    # objects are compact, manipulators are not
    manip = ["straight", "arched", "bent", "stick", "rake", "hook"]
    assert min(comp[o] for o in OBJECTS_2016) > comp[manip].max()
    # the balls are round from any side; the 2 x 4 brick is the most elongated object
    assert min(ecc[o] for o in ("wball", "bball", "yball", "orange")) > 0.95
    assert ecc["plego"] == min(ecc[o] for o in OBJECTS_2016)


def test_identical_masks_for_identical_seeds(tmp_path):
    one = imagine(["hook"], 3, seed=1, progress=False)
    two = imagine(["hook"], 3, seed=1, progress=False)
    assert one.rows == two.rows
    write_imagination(one, tmp_path / "a")
    write_imagination(two, tmp_path / "b")
    for i in range(3):
        assert (tmp_path / "a" / "hook" / f"{i:03d}.png").read_bytes() == (
            tmp_path / "b" / "hook" / f"{i:03d}.png"
        ).read_bytes()


def test_a_clipped_view_is_reported_not_described(tmp_path, monkeypatch):
    # a far-off neck: the eye looks away and only part of the hand is in the image
    monkeypatch.setattr(eye, "LOGGED_NECK_DEG", (-30.0, 0.0, -12.0))
    result = imagine(["straight"], 2, progress=False)
    assert result.rows == []
    assert {f[2] for f in result.failures} <= {"silhouette clipped by the image border",
                                               "empty silhouette (the shape is out of view)"}
    write_imagination(result, tmp_path)
    assert "straight" in (tmp_path / "view_errors.csv").read_text()


def test_fidelity_views_table_counts_what_matches(run, capsys):
    from icub_aff_sim.cli import main

    out, _ = run
    assert main(["fidelity", "--views", str(out)]) == 0
    text = capsys.readouterr().out
    assert text.count("\n") == 1 + 50 + 2  # header, 10 shapes x 5 descriptors, counts
    hands = int(text.split("hands: ")[1].split(" of 15")[0])
    assert hands == 15  # measured: 15 of 15 hand means within 0.05 (docs/calibration/hands.md)
    assert "of which the 2017 campaign's tools and objects (stick, rake, hook, pear, ylego)" in text
    campaign = int(text.split("(stick, rake, hook, pear, ylego): ")[1].split(" of 25")[0])
    assert campaign >= 16  # measured: 16 of 25 at seed 0 and at the paper's seed 2017 (docs/calibration/tools.md)
    within = {o: sum(line.split()[-1] == "yes" for line in text.splitlines() if line.startswith(o + " "))
              for o in ("lemon", "wball")}
    # measured at seed 0: the lemon 4 of 5, the wball 2 of 5 (a 7 x 5 cm lemon 0, a 6.5 cm
    # ball 1; assets/objects/README.md)
    assert within["lemon"] >= 4 and within["wball"] >= 2
    assert main(["fidelity", "--views", str(out / "nothing")]) == 2


def test_the_ylego_looks_as_square_from_the_eye_as_the_real_one(run):
    from icub_aff_sim.analysis.fidelity import view_fidelity
    from icub_aff_sim.models import props

    out, _ = run
    rows = [r for r in view_fidelity(pq.read_table(out / "views.parquet")) if r.shape == "ylego"]
    # measured at seed 0: all five means within 0.1-0.8 published sd; a 6.4 x 3.2 cm
    # footprint gives eccentricity 0.56 (1.2 sd) and compactness 0.71 (1.1 sd)
    # (docs/calibration/objects.md)
    assert [r.descriptor for r in rows if not r.within] == []
    # its 3 x 4 studs (a Duplo brick's 16 mm pitch) lie on its top face, as the trials' block's
    size = props.OBJECT_SPECS["ylego"].size
    studs = props.box_studs(size)
    assert len(studs) == 12 and len(props.box_studs((0.032, 0.016, 0.016))) == 8
    assert max(abs(x) for x, _ in studs) < size[0] and max(abs(y) for _, y in studs) < size[1]
    scene = build_scene("straight", "ylego", table=True)
    assert len(scene.object_geoms) == 13  # the body and its studs


def boxes_2016() -> dict[str, tuple[float, float]]:
    """Per object of the 2016 descriptor table, the median rotated box of its silhouettes
    (long side, short side) [px at 320x200]."""
    sides: dict[str, list[tuple[float, float]]] = {}
    for line in DESC_2016.read_text().splitlines():
        f = line.split()
        if len(f) > 5 and f[0] == "desc":
            w, h = float(f[4]), float(f[5])  # objDesc.roi_width, objDesc.roi_height
            sides.setdefault(f[1], []).append((max(w, h), min(w, h)))
    return {k: (statistics.median(a for a, _ in v), statistics.median(b for _, b in v)) for k, v in sides.items()}


def our_boxes(result) -> dict[str, tuple[float, float]]:
    """Per object, the median rotated box (cv2.minAreaRect) of its imagination masks [px]."""
    sides: dict[str, list[tuple[float, float]]] = {}
    for v in result.views:
        if v.shape in OBJECTS_2016:
            (_, (w, h), _) = cv2.minAreaRect(cv2.findNonZero(v.mask.astype(np.uint8)))
            sides.setdefault(v.shape, []).append((max(w, h), min(w, h)))
    return {k: (statistics.median(a for a, _ in v), statistics.median(b for _, b in v)) for k, v in sides.items()}


@pytest.mark.parametrize("obj", [o for o in OBJECTS_2016 if o != "pear"])
def test_each_object_is_as_large_against_the_pear_as_the_2016_camera_saw_it(run, obj):
    if not DESC_2016.is_file():
        pytest.skip(f"the 2016 tool dataset's descriptor table is not at {DESC_2016} "
                    "(set ICUB_AFF_SIM_TOOLS_2016 to its folder)")
    real, ours = boxes_2016(), our_boxes(run[1])
    assert len(ours) == len(OBJECTS_2016)
    for side, name in enumerate(("long", "short")):
        expected = real[obj][side] / real["pear"][side]
        got = ours[obj][side] / ours["pear"][side]
        assert abs(got / expected - 1) < 0.20, (
            f"{obj}'s {name} side is {got:.2f} of the pear's, the 2016 camera's {expected:.2f}")
