"""Fidelity against the real robot and the effects figure."""

import cv2
import numpy as np
import pytest

from icub_aff_sim.analysis.fidelity import (
    CellEffect,
    agrees,
    fidelity,
    format_fidelity,
    mean_z,
    off_axis_close,
    off_axis_z,
    real_effects,
)
from icub_aff_sim.cli import main
from icub_aff_sim.storage.schema import trials_table, write_part


def row(man, obj, action, dx, dy, i=0, status="ok"):
    return {
        "trial_id": f"{man}-{obj}-{action}-{i:03d}", "manipulator": man, "object": obj,
        "action": action, "repetition": i, "seed": i, "status": status, "reason": "",
        "init_x": -0.35, "init_y": -0.2, "final_x": -0.35 + dx, "final_y": -0.2 + dy,
        "dx": dx, "dy": dy, "touched": True, "object_yaw": 0.0, "friction": 0.5,
        "mass": 0.05, "sim_time": 5.0,
    }


def test_real_table_has_the_48_published_cells():
    real = real_effects()
    assert len(real) == 48
    assert real[("rake", "ylego", "draw")] == CellEffect(0.111, 0.058, 0.068, 0.095)


@pytest.mark.parametrize(
    "sim_main, action, expected",
    [
        (-0.12, "tapFromRight", True),  # real -0.129: same sign, moving
        (0.12, "tapFromRight", False),  # wrong sign
        (-0.01, "tapFromRight", False),  # not moving where the real one moves
        (0.004, "draw", True),  # real -0.003: neither moves, the sign does not matter
    ],
)
def test_agreement_rule(sim_main, action, expected):
    real = real_effects()[("straight", "pear", action)]
    sim = CellEffect(sim_main, 0, 0, 0) if action == "draw" else CellEffect(0, 0, sim_main, 0)
    assert agrees(sim, real, action) is expected


def test_off_axis_closeness_in_real_sd_with_a_floor():
    # the robot's bent hand tapping the ylego from the left: dx +1.2 +- 0.5 cm, dy +5.4 +- 0.6
    real = real_effects()[("bent", "ylego", "tapFromLeft")]
    away = CellEffect(-0.008, 0.01, 0.108, 0.01)  # pushed away from the robot, twice as far
    assert off_axis_z(away, real, "tapFromLeft") == pytest.approx(2.0)  # sd 0.5 cm floored at 1 cm
    assert not off_axis_close(away, real, "tapFromLeft")
    assert off_axis_close(CellEffect(0.02, 0.01, 0.108, 0.01), real, "tapFromLeft")  # 0.8 sd
    assert mean_z(away, real, "dy") == pytest.approx(5.4)  # the main axis: agrees, yet 5.4 sd off
    assert agrees(away, real, "tapFromLeft")
    # the report's line counts both axes over the cells with data and names the furthest
    rows = [row("bent", "ylego", "tapFromLeft", -0.008, 0.108, i) for i in range(3)]
    rows += [row("straight", "pear", "draw", -0.003, 0.005, i) for i in range(3)]
    text = format_fidelity(fidelity(trials_table(rows)))
    assert ("means within 1.5 real sd (at least 1 cm) of the real ones: main axis 1 of 2 cells, "
            "off the main axis 1 of 2; furthest off it: bent ylego tapFromLeft 2.0 sd") in text


def test_fidelity_counts_only_ok_trials_and_cells_with_data():
    rows = [row("straight", "pear", "push", -0.08 + 0.01 * i, 0.0, i) for i in range(3)]
    rows.append(row("straight", "pear", "push", 0.3, 0.0, 9, status="unstable"))
    table = trials_table(rows)
    out = {r.cell: r for r in fidelity(table)}
    cell = out[("straight", "pear", "push")]
    assert cell.sim.n == 3 and cell.sim.mean_dx == pytest.approx(-0.07)
    assert cell.agree is True
    assert out[("rake", "pear", "draw")].sim is None


def test_cli_fidelity_and_plot(tmp_path, capsys):
    rows = [row(m, "ylego", a, dx, dy, i) for i, (m, a, dx, dy) in enumerate([
        ("straight", "tapFromLeft", 0.0, 0.09), ("straight", "draw", 0.002, 0.0),
        ("rake", "draw", 0.11, 0.01), ("rake", "push", -0.1, 0.0),
    ])]
    write_part(trials_table(rows), tmp_path / "trials" / "part-0.parquet")
    assert main(["fidelity", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    assert "agreement: 4 of 4 cells with data" in out
    assert main(["plot-effects", str(tmp_path)]) == 0
    img = cv2.imread(str(tmp_path / "report" / "effects.png"))
    assert img is not None and img.shape[1] > 600


def test_cli_refuses_a_folder_that_is_not_a_run(tmp_path, capsys):
    assert main(["fidelity", str(tmp_path)]) == 2
    assert "is not a run directory" in capsys.readouterr().err


def _views(rows):
    from icub_aff_sim.core.names import DESCRIPTORS
    from icub_aff_sim.storage.schema import views_table

    return views_table([{"shape": s, "view": i, **dict.fromkeys(DESCRIPTORS, 0.0), **d}
                        for i, (s, d) in enumerate(rows)])


def test_hand_view_distances_in_pooled_real_sd():
    from icub_aff_sim.analysis.fidelity import format_hand_view_distances, hand_view_distances

    # real: straight compactness 0.50, 0.52; arched 0.54, 0.56 -> pooled sd (ddof 1) of
    # [0.50, 0.52, 0.54, 0.56] = 0.02582; every other descriptor constant (sd 0)
    real = _views([("straight", {"compactness": 0.50}), ("straight", {"compactness": 0.52}),
                   ("arched", {"compactness": 0.54}), ("arched", {"compactness": 0.56}),
                   ("stick", {"compactness": 0.9})])
    sim = _views([("straight", {"compactness": 0.48}), ("arched", {"compactness": 0.60}),
                  ("bent", {"compactness": 0.5})])
    rows = hand_view_distances(sim, real)
    assert {r.posture for r in rows} == {"straight", "arched"}  # bent: no real views
    assert len(rows) == 2 * 12  # the 12 network descriptors, convexityDefects left out
    comp = {r.posture: r for r in rows if r.descriptor == "compactness"}
    pooled = np.std([0.50, 0.52, 0.54, 0.56], ddof=1)
    assert comp["straight"].pooled_sd == pytest.approx(pooled)
    assert comp["straight"].distance_sd == pytest.approx((0.48 - 0.51) / pooled)  # -1.16
    assert comp["arched"].distance_sd == pytest.approx((0.60 - 0.55) / pooled)  # +1.94
    text = format_hand_view_distances(rows)
    assert "-1.2" in text.splitlines()[2] and "+1.9" in text.splitlines()[3]


def test_cli_fidelity_real_views(tmp_path, capsys):
    from icub_aff_sim.storage.tables import write_views

    real = _views([("straight", {"compactness": 0.50, "convexity": 0.8}),
                   ("straight", {"compactness": 0.52, "convexity": 0.9})])
    sim = _views([("straight", {"compactness": 0.51, "convexity": 0.85}),
                  ("pear", {"compactness": 0.8})])
    (tmp_path / "sim").mkdir()
    (tmp_path / "real" / "views").mkdir(parents=True)
    write_views(sim, tmp_path / "sim")
    write_views(real, tmp_path / "real" / "views")  # a run: RUN/views/views.parquet
    assert main(["fidelity", "--views", str(tmp_path / "sim"),
                 "--real-views", str(tmp_path / "real")]) == 0
    out = capsys.readouterr().out
    assert "hands in the network's 12 descriptors" in out and "straight" in out.splitlines()[-1]
    assert main(["fidelity", "--real-views", str(tmp_path / "real")]) == 2
    assert "--views" in capsys.readouterr().err
    assert main(["fidelity", "--views", str(tmp_path / "sim"),
                 "--real-views", str(tmp_path / "nothing")]) == 2
