"""AffordanceNetwork: the paper's pipeline, posteriors equal to pgmpy's, save and load."""

from __future__ import annotations

import json
import subprocess
import sys
import warnings

import numpy as np
import pytest

from icub_aff_sim.core.errors import ModelError
from icub_aff_sim.learning.network import EFFECT_EDGES, AffordanceNetwork


def synthetic_rows(n: int = 3000, seed: int = 0):
    """Features driven by one latent shape factor per block (so it is the first principal
    component); the manipulator's factor decides the draw effect."""
    rng = np.random.default_rng(seed)
    s, t = rng.normal(size=n), rng.normal(size=n)
    h = 5.0 + s[:, None] * np.linspace(1, 2, 12) + rng.normal(0, 0.3, (n, 12))
    o = -1.0 + t[:, None] * np.linspace(2, 1, 12) + rng.normal(0, 0.3, (n, 12))
    a = rng.integers(1, 5, n)
    dx = np.where((a == 3) & (s > 0.0), 0.08, -0.01) + rng.normal(0, 0.01, n)
    dy = np.where(a == 1, -0.1, np.where(a == 2, 0.1, 0.0)) + rng.normal(0, 0.01, n)
    return h, o, a, np.column_stack([dx, dy])


@pytest.fixture(scope="module")
def trained():
    h, o, a, e = synthetic_rows()
    return AffordanceNetwork().fit(h, o, a, e), (h, o, a, e)


def test_effect_bins_use_the_paper_edges():
    net = AffordanceNetwork()
    e = np.array([[-0.0601, -0.06], [-0.025, 0.0], [0.0249, 0.025], [0.0599, 0.06], [0.5, -0.5]])
    assert net.effect_bins(e).tolist() == [[0, 1], [2, 2], [2, 3], [3, 4], [4, 0]]
    assert EFFECT_EDGES == (-0.06, -0.025, 0.025, 0.06)


def test_pipeline_zscore_pca_median(trained):
    net, (h, o, a, e) = trained
    x = np.hstack([h, o])
    assert np.allclose(net.preprocessing.mean, x.mean(0))
    assert np.allclose(net.preprocessing.std, x.std(0, ddof=1))
    comps = net.components(h, o)
    assert comps.shape == (len(h), 4)
    # PCA of the z-scored block: components are uncorrelated and ordered by variance
    assert abs(np.corrcoef(comps[:, 0], comps[:, 1])[0, 1]) < 1e-6
    assert comps[:, 0].var() > comps[:, 1].var()
    # median split: half the training rows in each bin of each component
    codes = net.evidence(h, o, a)[:, 1:]
    assert np.allclose(codes.mean(axis=0), 0.5, atol=1e-3)
    # test rows use the training statistics, not their own
    shifted = net.components(h + 1.0, o)
    assert not np.allclose(shifted[:, :2], comps[:, :2])
    assert np.allclose(shifted[:, 2:], comps[:, 2:])


def test_posteriors_are_products_of_the_cpds_and_sum_to_one(trained):
    net, (h, o, a, e) = trained
    p = net.posteriors(h[:50], o[:50], a[:50])
    assert p.shape == (50, 5, 5) and np.allclose(p.sum(axis=(1, 2)), 1.0)
    px, py = net.marginals(h[:50], o[:50], a[:50])
    assert np.allclose(p.sum(axis=2), px) and np.allclose(p.sum(axis=1), py)
    # the network learned the rule: draw with a high first descriptor moves the object +x
    bins = net.predict_bins(h, o, a)
    factor = h.mean(axis=1)
    draw_hi, draw_lo = (a == 3) & (factor > 6.5), (a == 3) & (factor < 3.5)
    assert (bins[draw_hi, 0] == 4).mean() > 0.9 and (bins[draw_lo, 0] == 2).mean() > 0.9
    assert (bins[a == 1, 1] == 0).all() and (bins[a == 2, 1] == 4).all()


def test_cpd_path_equals_variable_elimination(trained):
    """The fast path reads the CPDs; it must equal pgmpy's VariableElimination answer,
    queried once per distinct evidence row, and per row, including unseen configurations."""
    net, (h, o, a, e) = trained
    rng = np.random.default_rng(1)
    idx = rng.choice(len(h), 400, replace=False)
    fast = net.posteriors(h[idx], o[idx], a[idx])
    slow = net.posteriors(h[idx], o[idx], a[idx], engine="pgmpy")
    assert np.abs(fast - slow).max() < 1e-12
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", FutureWarning)
        from pgmpy.inference import VariableElimination
    ve = VariableElimination(net.bayesian_network)
    ev = net.evidence(h[idx[:5]], o[idx[:5]], a[idx[:5]])
    for row, p in zip(ev, fast[:5], strict=True):
        evidence = {"Action": int(net.actions[row[0]]),
                    **{f"Component{j + 1}": int(c) for j, c in enumerate(row[1:])}}
        f = ve.query(["EffectX", "EffectY"], evidence=evidence, joint=True, show_progress=False)
        values = np.transpose(f.values, [f.variables.index("EffectX"),
                                         f.variables.index("EffectY")])
        assert np.abs(values - p).max() < 1e-12


def test_unseen_parent_configuration_is_uniform():
    h, o, a, e = synthetic_rows(400)
    keep = a != 4  # push never trained
    net = AffordanceNetwork().fit(h[keep], o[keep], a[keep], e[keep])
    p = net.posteriors(h[:3], o[:3], np.full(3, 4))
    assert np.allclose(p, 1 / 25)
    assert not net.seen(h[:3], o[:3], np.full(3, 4)).any()
    assert np.abs(p - net.posteriors(h[:3], o[:3], np.full(3, 4), engine="pgmpy")).max() < 1e-12


def test_states_exist_even_when_unseen_in_training():
    h, o, a, e = synthetic_rows(400)
    e = np.zeros_like(e)  # every effect in bin 2
    net = AffordanceNetwork().fit(h, o, a, e)
    px, py = net.marginals(h[:5], o[:5], a[:5])
    assert px.shape == (5, 5) and np.allclose(px[:, 2], 1.0) and np.allclose(px[:, [0, 1, 3, 4]], 0)
    assert net.state_names["EffectX"] == [0, 1, 2, 3, 4]
    assert net.state_names["Action"] == [1, 2, 3, 4]


def test_hyperparameters_are_arguments():
    h, o, a, e = synthetic_rows(600)
    net = AffordanceNetwork(n_components=3, component_bins=3,
                            effect_edges=(-0.05, 0.0, 0.05)).fit(h, o, a, e)
    assert net.parent_nodes == ("Action", *(f"Component{i}" for i in range(1, 7)))
    assert net.posteriors(h[:4], o[:4], a[:4]).shape == (4, 4, 4)
    codes = net.evidence(h, o, a)[:, 1:]
    assert set(np.unique(codes)) == {0, 1, 2}
    with pytest.raises(ModelError, match="strictly increasing"):
        AffordanceNetwork(effect_edges=(0.1, 0.0))
    with pytest.raises(ModelError, match="n_components"):
        AffordanceNetwork(n_components=13)


def test_bad_inputs_are_refused(trained):
    net, (h, o, a, e) = trained
    with pytest.raises(ModelError, match="unknown action id 7"):
        net.posteriors(h[:2], o[:2], np.array([1, 7]))
    with pytest.raises(ModelError, match=r"\(n, 12\)"):
        net.posteriors(h[:2, :5], o[:2], a[:2])
    with pytest.raises(ModelError, match="NaN"):
        net.posteriors(np.full((1, 12), np.nan), o[:1], a[:1])
    with pytest.raises(ModelError, match="not trained"):
        AffordanceNetwork().posteriors(h[:1], o[:1], a[:1])


def test_saved_network_loads_to_identical_posteriors(trained, tmp_path):
    net, (h, o, a, e) = trained
    path = net.save(tmp_path / "net.json")
    data = json.loads(path.read_text())
    assert data["format_version"] == 1 and len(data["checksum"]) == 64
    assert {"zscore", "pca", "component_edges", "cpds", "state_names"} <= set(data)
    back = AffordanceNetwork.load(path)
    assert np.array_equal(back.posteriors(h, o, a), net.posteriors(h, o, a))
    # bit for bit, down to the components: a view on the median must not change bin
    assert np.array_equal(back.components(h, o), net.components(h, o))
    assert back.training_fingerprint == net.training_fingerprint
    assert back.hyperparameters == net.hyperparameters
    # the pgmpy network rebuilt from the file answers the same
    assert np.abs(back.posteriors(h[:50], o[:50], a[:50], engine="pgmpy")
                  - net.posteriors(h[:50], o[:50], a[:50])).max() < 1e-12


def test_tampered_or_foreign_model_files_are_refused(trained, tmp_path):
    net, _ = trained
    path = net.save(tmp_path / "net.json")
    data = json.loads(path.read_text())
    data["cpds"]["EffectX"][0][0] += 0.01
    (tmp_path / "tampered.json").write_text(json.dumps(data))
    with pytest.raises(ModelError, match=r"tampered\.json fails its checksum: it was modified"):
        AffordanceNetwork.load(tmp_path / "tampered.json")
    data = json.loads(path.read_text())
    data["format_version"] = 2
    (tmp_path / "v2.json").write_text(json.dumps(data))
    with pytest.raises(ModelError, match="model format version 2; this icub-aff-sim reads "
                                         "version 1"):
        AffordanceNetwork.load(tmp_path / "v2.json")
    (tmp_path / "junk.json").write_text("{not json")
    with pytest.raises(ModelError, match="is not valid JSON"):
        AffordanceNetwork.load(tmp_path / "junk.json")
    (tmp_path / "other.json").write_text(json.dumps({"weights": [1, 2]}))
    with pytest.raises(ModelError, match="is not an icub-aff-sim affordance network"):
        AffordanceNetwork.load(tmp_path / "other.json")
    with pytest.raises(ModelError, match="cannot read model"):
        AffordanceNetwork.load(tmp_path / "missing.json")


def test_a_loaded_network_predicts_without_pgmpy_or_sklearn(trained, tmp_path):
    net, _ = trained
    path = net.save(tmp_path / "net.json")
    code = (
        "import sys, numpy as np\n"
        "from icub_aff_sim.learning.network import AffordanceNetwork\n"
        f"net = AffordanceNetwork.load({str(path)!r})\n"
        "p = net.posteriors(np.ones((3, 12)), np.zeros((3, 12)), np.array([1, 2, 3]))\n"
        "assert p.shape == (3, 5, 5)\n"
        "print(sorted(m for m in ('pgmpy', 'sklearn') if m in sys.modules))\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"


def test_components_do_not_depend_on_row_position_or_layout(trained):
    """Copies of one view must get bit-identical components wherever they sit (the bins of
    views on the training median depend on it)."""
    net, (h, o, a, e) = trained
    ref = net.components(h, o)
    shifted = net.components(h[1:], o[1:])
    assert np.array_equal(shifted, ref[1:])
    fortran = net.components(np.asfortranarray(h[::-1]), np.asfortranarray(o[::-1]))
    assert np.array_equal(fortran[::-1], ref)
    one = net.components(np.repeat(h[7:8], 4099, axis=0), np.repeat(o[7:8], 4099, axis=0))
    assert (one == ref[7]).all()
