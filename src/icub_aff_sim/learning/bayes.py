"""The network's pgmpy side: maximum-likelihood CPDs, the rebuilt network, exact inference.

The affordance network keeps its CPDs as dense numpy arrays (axes: Action, Component1..,
effect bin) and predicts with numpy alone; pgmpy fits them (DiscreteMLE), rebuilds a
DiscreteBayesianNetwork from them after a load, and answers the ``engine="pgmpy"``
queries by variable elimination. pgmpy is imported only inside these functions.
"""

from __future__ import annotations

import warnings

import numpy as np

EFFECTS = ("EffectX", "EffectY")


def fit_mle(parents: dict[str, np.ndarray], effect_bins: np.ndarray,
            states: dict[str, list[int]]) -> tuple[object, np.ndarray, dict[str, np.ndarray]]:
    """Fit every CPD by maximum likelihood on the parents' states (``parents``: node ->
    (n,) states, in the CPD axes' order) and the (n, 2) effect bins. Returns the pgmpy
    network, the effect CPDs (2, *parent shape, bins) and each parent's prior."""
    import pandas as pd

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", FutureWarning)  # pgmpy's own deprecation notices
        from pgmpy.models import DiscreteBayesianNetwork
        from pgmpy.parameter_estimator import DiscreteMLE

    nodes = tuple(parents)
    data = {**parents, "EffectX": effect_bins[:, 0], "EffectY": effect_bins[:, 1]}
    df = pd.DataFrame({k: pd.Series(v, dtype="int64") for k, v in data.items()})
    bn = DiscreteBayesianNetwork([(p, e) for p in nodes for e in EFFECTS])
    bn.fit(df, estimator=DiscreteMLE(state_names=states))
    effect_cpd = np.stack([dense_cpd(bn.get_cpds(node), node, nodes, states)
                           for node in EFFECTS])
    priors = {node: dense_prior(bn.get_cpds(node), node, states) for node in nodes}
    return bn, effect_cpd, priors


def dense_cpd(cpd, node: str, parent_nodes: tuple[str, ...],
              states: dict[str, list[int]]) -> np.ndarray:
    """A fitted effect CPD as an array [action, component1, ..., effect bin], state
    indices in our declared order whatever order pgmpy keeps them in."""
    values = np.asarray(cpd.values, dtype=np.float64)  # axes: cpd.variables
    order = [*parent_nodes, node]
    values = np.transpose(values, [cpd.variables.index(v) for v in order])
    for axis, var in enumerate(order):
        idx = [list(cpd.state_names[var]).index(s) for s in states[var]]
        values = np.take(values, idx, axis=axis)
    return values


def dense_prior(cpd, node: str, states: dict[str, list[int]]) -> np.ndarray:
    idx = [list(cpd.state_names[node]).index(s) for s in states[node]]
    return np.asarray(cpd.values, dtype=np.float64).reshape(-1)[idx]


def build_network(parent_nodes: tuple[str, ...], states: dict[str, list[int]],
                  priors: dict[str, np.ndarray], effect_cpd: np.ndarray):
    """The pgmpy DiscreteBayesianNetwork of the dense CPDs (2, *parent shape, bins)."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", FutureWarning)
        from pgmpy.factors.discrete import TabularCPD
        from pgmpy.models import DiscreteBayesianNetwork

    parent_shape, n_bins = effect_cpd.shape[1:-1], effect_cpd.shape[-1]
    bn = DiscreteBayesianNetwork([(p, e) for p in parent_nodes for e in EFFECTS])
    cpds = []
    for node in parent_nodes:
        p = priors[node]
        cpds.append(TabularCPD(node, len(p), p.reshape(-1, 1),
                               state_names={node: states[node]}))
    for k, node in enumerate(EFFECTS):
        table = effect_cpd[k].reshape(-1, n_bins).T
        cpds.append(TabularCPD(
            node, n_bins, table, evidence=list(parent_nodes),
            evidence_card=list(parent_shape),
            state_names={v: states[v] for v in (node, *parent_nodes)},
        ))
    bn.add_cpds(*cpds)
    return bn


def eliminate(bn, cfg: np.ndarray, parent_nodes: tuple[str, ...],
              parent_shape: tuple[int, ...], states: dict[str, list[int]],
              config_counts: np.ndarray) -> np.ndarray:
    """(n, bins, bins) p(EffectX, EffectY | parents) by pgmpy's VariableElimination, once
    per distinct parent configuration (``cfg``: flat indices over ``parent_shape``); an
    unseen configuration gives the uniform distribution."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", FutureWarning)
        from pgmpy.inference import VariableElimination
    infer = VariableElimination(bn)
    n_bins = len(states["EffectX"])
    out = np.empty((len(cfg), n_bins, n_bins))
    unique, inverse = np.unique(cfg, return_inverse=True)
    for k, c in enumerate(unique):
        idx = np.unravel_index(int(c), parent_shape)
        evidence = {node: states[node][int(i)] for node, i in zip(parent_nodes, idx,
                                                                     strict=True)}
        if config_counts[c] == 0:
            out[inverse == k] = 1.0 / n_bins**2
            continue
        f = infer.query(["EffectX", "EffectY"], evidence=evidence, joint=True,
                        show_progress=False)
        values = np.transpose(f.values, [f.variables.index("EffectX"),
                                         f.variables.index("EffectY")])
        ix = [list(f.state_names["EffectX"]).index(s) for s in states["EffectX"]]
        iy = [list(f.state_names["EffectY"]).index(s) for s in states["EffectY"]]
        out[inverse == k] = values[np.ix_(ix, iy)]
    return out


__all__ = ["build_network", "dense_cpd", "dense_prior", "eliminate", "fit_mle"]
