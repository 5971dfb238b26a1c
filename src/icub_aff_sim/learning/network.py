"""AffordanceNetwork: the Bayesian network of the 2017 paper (docs/reference.md section 6).

The shape features preprocessed into component bins (preprocess.py: z-score, PCA per
block, equal-frequency bins), and a pgmpy DiscreteBayesianNetwork of 7 nodes,
Component1..4 and Action each a parent of EffectX and of EffectY, fitted by maximum
likelihood (bayes.py).

Posteriors. With every parent observed, EffectX and EffectY are independent given
the parents, so p(EffectX, EffectY | M, O, A) is the outer product of the two CPD
columns of that parent configuration. The default path reads those columns straight
from the fitted CPDs for all rows at once; ``engine="pgmpy"`` asks pgmpy's
VariableElimination once per distinct evidence row (the tests prove both agree).
A parent configuration never seen in training gives the uniform distribution.

Save and load: plain JSON (no pickle), with a format version and a checksum, so a
file edited by hand or written by another version is refused with a ModelError.
pgmpy and scikit-learn are imported only to fit (and for the pgmpy engine): a loaded
network predicts with numpy alone.
"""

from __future__ import annotations

import hashlib
import json
from collections.abc import Sequence
from pathlib import Path

import numpy as np
import numpy.typing as npt

from .. import __version__
from ..core.errors import ModelError
from ..core.io import atomic_write_bytes
from . import bayes
from .preprocess import N_FEATURES, Preprocessing, as_matrix

FORMAT = "icub-aff-sim/affordance-network"
FORMAT_VERSION = 1

#: Effect bin edges of the paper [m]: 5 bins, left-closed (x < -0.06 is bin 0, x >= 0.06 bin 4).
EFFECT_EDGES: tuple[float, ...] = (-0.06, -0.025, 0.025, 0.06)
#: The action states: the published action ids (tapFromRight 1, tapFromLeft 2, draw 3, push 4).
ACTION_STATES: tuple[int, ...] = (1, 2, 3, 4)


def training_fingerprint(
    manipulator: npt.ArrayLike,
    obj: npt.ArrayLike,
    actions: npt.ArrayLike,
    effects: npt.ArrayLike,
    hyperparameters: dict,
) -> str:
    """sha256 of the exact training rows and hyper-parameters: a cached network is
    reused only when this matches."""
    h = hashlib.sha256()
    for a, dtype in ((manipulator, np.float64), (obj, np.float64), (actions, np.int64),
                     (effects, np.float64)):
        arr = np.ascontiguousarray(np.asarray(a, dtype=dtype))
        h.update(str(arr.shape).encode())
        h.update(arr.tobytes())
    h.update(json.dumps(hyperparameters, sort_keys=True).encode())
    return h.hexdigest()


def _checksum(payload: dict) -> str:
    text = json.dumps(payload, sort_keys=True, separators=(",", ":"), allow_nan=False)
    return hashlib.sha256(text.encode()).hexdigest()


class AffordanceNetwork:
    """p(EffectX, EffectY | manipulator shape, object shape, action), learned by counting.

    Args:
        n_components: PCA components kept per block (paper: 2).
        component_bins: equal-frequency bins per component (paper: 2, the median split;
            a value at or below an edge falls in the lower bin).
        effect_edges: effect bin edges [m], increasing, shared by x and y (paper:
            -0.06, -0.025, 0.025, 0.06, giving 5 bins).
        actions: the action states (paper: ids 1-4).
    """

    def __init__(
        self,
        n_components: int = 2,
        component_bins: int = 2,
        effect_edges: Sequence[float] = EFFECT_EDGES,
        actions: Sequence[int] = ACTION_STATES,
    ) -> None:
        if not (isinstance(n_components, int) and 1 <= n_components <= N_FEATURES):
            raise ModelError(f"n_components must be an integer in 1..{N_FEATURES}, got {n_components}")
        if not (isinstance(component_bins, int) and component_bins >= 2):
            raise ModelError(f"component_bins must be an integer >= 2, got {component_bins}")
        edges = np.asarray(effect_edges, dtype=np.float64)
        if edges.ndim != 1 or len(edges) < 1 or not np.all(np.diff(edges) > 0):
            raise ModelError(f"effect_edges must be strictly increasing, got {list(effect_edges)}")
        if len(set(actions)) != len(actions) or not actions:
            raise ModelError(f"actions must be distinct ids, got {list(actions)}")
        self.n_components = n_components
        self.component_bins = component_bins
        self.effect_edges = tuple(float(e) for e in edges)
        self.actions = tuple(int(a) for a in actions)
        self._fitted = False
        self.preprocessing: Preprocessing | None = None
        self._bn = None  # the pgmpy network, built on demand after load

    # --- names ---------------------------------------------------------------------
    @property
    def hyperparameters(self) -> dict:
        return {
            "n_components": self.n_components,
            "component_bins": self.component_bins,
            "effect_edges": list(self.effect_edges),
            "actions": list(self.actions),
        }

    @property
    def component_nodes(self) -> tuple[str, ...]:
        return tuple(f"Component{i + 1}" for i in range(2 * self.n_components))

    @property
    def parent_nodes(self) -> tuple[str, ...]:
        """Parents of EffectX and EffectY, in the order of the CPD array axes."""
        return ("Action", *self.component_nodes)

    @property
    def n_effect_bins(self) -> int:
        return len(self.effect_edges) + 1

    @property
    def state_names(self) -> dict[str, list[int]]:
        names = {c: list(range(self.component_bins)) for c in self.component_nodes}
        names["Action"] = list(self.actions)
        names["EffectX"] = list(range(self.n_effect_bins))
        names["EffectY"] = list(range(self.n_effect_bins))
        return names

    @property
    def parent_shape(self) -> tuple[int, ...]:
        return (len(self.actions), *([self.component_bins] * (2 * self.n_components)))

    @property
    def is_fitted(self) -> bool:
        return self._fitted

    def _require_fitted(self) -> None:
        if not self._fitted:
            raise ModelError("the network is not trained: call fit() or load a saved network")

    # --- features -> evidence ------------------------------------------------------
    def effect_bins(self, effects: npt.ArrayLike) -> np.ndarray:
        """(n, 2) effect bin ids of (dx, dy) [m]; bins are left-closed."""
        e = as_matrix(effects, "effects", 2)
        return np.searchsorted(np.asarray(self.effect_edges), e, side="right").astype(np.int64)

    def components(self, manipulator: npt.ArrayLike, obj: npt.ArrayLike) -> np.ndarray:
        """(n, 2k) continuous PCA components: manipulator block first, then object block."""
        self._require_fitted()
        h = as_matrix(manipulator, "manipulator features", N_FEATURES)
        o = as_matrix(obj, "object features", N_FEATURES)
        if len(h) != len(o):
            raise ModelError(f"{len(h)} manipulator rows but {len(o)} object rows")
        return self.preprocessing.components(h, o)

    def _action_codes(self, actions: npt.ArrayLike) -> np.ndarray:
        a = np.asarray(actions)
        if a.ndim != 1:
            raise ModelError(f"actions must be a 1-D array of action ids, got shape {a.shape}")
        try:
            ids = a.astype(np.int64)
        except (TypeError, ValueError):
            raise ModelError(f"actions must be action ids {list(self.actions)}, got {a[:3]}...") from None
        states = np.asarray(self.actions, dtype=np.int64)
        order = np.argsort(states)
        pos = np.clip(np.searchsorted(states[order], ids), 0, len(states) - 1)
        bad = states[order][pos] != ids
        if bad.any():
            raise ModelError(f"unknown action id {ids[bad][0]}; known: {list(self.actions)}")
        return order[pos]

    def evidence(self, manipulator: npt.ArrayLike, obj: npt.ArrayLike,
                 actions: npt.ArrayLike) -> np.ndarray:
        """(n, 1 + 2k) state indices of the parents (Action, Component1..): the evidence."""
        comps = self.components(manipulator, obj)
        a = self._action_codes(actions)
        if len(a) != len(comps):
            raise ModelError(f"{len(a)} actions but {len(comps)} feature rows")
        return np.column_stack([a, self.preprocessing.codes(comps)])

    def _configs(self, manipulator, obj, actions) -> np.ndarray:
        """Flat index of each row's parent configuration (row-major over parent_shape)."""
        comps = self.components(manipulator, obj)
        a = self._action_codes(actions)
        if len(a) != len(comps):
            raise ModelError(f"{len(a)} actions but {len(comps)} feature rows")
        codes = self.preprocessing.codes(comps)
        cfg = a * (self.component_bins ** codes.shape[1])
        for j in range(codes.shape[1]):
            cfg += codes[:, j] * self.component_bins ** (codes.shape[1] - 1 - j)
        return cfg

    # --- fit -----------------------------------------------------------------------
    def fit(self, manipulator: npt.ArrayLike, obj: npt.ArrayLike, actions: npt.ArrayLike,
            effects: npt.ArrayLike) -> AffordanceNetwork:
        """Learn from training rows: manipulator and object features (n, 12) each, action
        ids (n,), effects (n, 2) [m]."""
        h = as_matrix(manipulator, "manipulator features", N_FEATURES)
        o = as_matrix(obj, "object features", N_FEATURES)
        e = as_matrix(effects, "effects", 2)
        n = len(h)
        if not (len(o) == len(e) == n == len(np.asarray(actions))):
            raise ModelError("training arrays disagree in length: "
                             f"{n} manipulator, {len(o)} object, {len(e)} effect rows, "
                             f"{len(np.asarray(actions))} actions")
        if n < max(2, self.n_components):
            raise ModelError(f"too few training rows ({n}) to fit the network")
        a_codes = self._action_codes(actions)
        self.preprocessing = Preprocessing.fit(h, o, self.n_components, self.component_bins)
        self._fitted = True  # components() needs the bases
        codes = self.preprocessing.codes(self.components(h, o))
        eb = self.effect_bins(e)
        self._fit_bn(np.column_stack([a_codes, codes]), eb)
        self.training_rows = n
        self.training_fingerprint = training_fingerprint(h, o, actions, e, self.hyperparameters)
        return self

    def _fit_bn(self, parents: np.ndarray, eb: np.ndarray) -> None:
        nodes = {"Action": np.asarray(self.actions)[parents[:, 0]]}
        for j, c in enumerate(self.component_nodes):
            nodes[c] = parents[:, 1 + j]
        self._bn, self._effect_cpd, self._priors = bayes.fit_mle(nodes, eb, self.state_names)
        cfg = np.ravel_multi_index(tuple(parents.T), self.parent_shape)
        self._config_counts = np.bincount(cfg, minlength=int(np.prod(self.parent_shape)))
        self._uniform_unseen()

    def _uniform_unseen(self) -> None:
        # pgmpy's MLE already gives an unseen parent configuration uniform columns; we
        # enforce it here so the promise does not rest on a library detail.
        flat = self._effect_cpd.reshape(2, -1, self.n_effect_bins)
        flat[:, self._config_counts == 0, :] = 1.0 / self.n_effect_bins

    # --- queries -------------------------------------------------------------------
    def marginals(self, manipulator: npt.ArrayLike, obj: npt.ArrayLike,
                  actions: npt.ArrayLike) -> tuple[np.ndarray, np.ndarray]:
        """(p(EffectX | ...), p(EffectY | ...)), each (n, 5), for every row at once."""
        self._require_fitted()
        cfg = self._configs(manipulator, obj, actions)
        flat = self._effect_cpd.reshape(2, -1, self.n_effect_bins)
        return flat[0][cfg], flat[1][cfg]

    def posteriors(self, manipulator: npt.ArrayLike, obj: npt.ArrayLike,
                   actions: npt.ArrayLike, engine: str = "cpd") -> np.ndarray:
        """p(EffectX, EffectY | M, O, A): (n, 5, 5), rows EffectX, columns EffectY.

        ``engine="cpd"`` (default) reads the fitted CPDs; ``"pgmpy"`` asks pgmpy's
        VariableElimination once per distinct evidence row. Both give the same numbers.
        """
        if engine == "cpd":
            px, py = self.marginals(manipulator, obj, actions)
            return px[:, :, None] * py[:, None, :]
        if engine == "pgmpy":
            return bayes.eliminate(self.bayesian_network, self._configs(manipulator, obj, actions),
                                   self.parent_nodes, self.parent_shape, self.state_names,
                                   self._config_counts)
        raise ModelError(f"unknown engine {engine!r}; known: cpd, pgmpy")

    def predict_bins(self, manipulator: npt.ArrayLike, obj: npt.ArrayLike,
                     actions: npt.ArrayLike) -> np.ndarray:
        """(n, 2) most likely (EffectX, EffectY) bins: argmax per axis (ties: lowest bin)."""
        px, py = self.marginals(manipulator, obj, actions)
        return np.column_stack([px.argmax(axis=1), py.argmax(axis=1)])

    def seen(self, manipulator: npt.ArrayLike, obj: npt.ArrayLike,
             actions: npt.ArrayLike) -> np.ndarray:
        """(n,) True where the row's parent configuration occurred in training."""
        self._require_fitted()
        return self._config_counts[self._configs(manipulator, obj, actions)] > 0

    @property
    def bayesian_network(self):
        """The pgmpy DiscreteBayesianNetwork (rebuilt from the saved CPDs after a load)."""
        self._require_fitted()
        if self._bn is None:
            self._bn = bayes.build_network(self.parent_nodes, self.state_names, self._priors,
                                           self._effect_cpd)
        return self._bn

    # --- save / load ---------------------------------------------------------------
    def to_dict(self) -> dict:
        """The trained network as plain JSON-able data, with a checksum."""
        self._require_fitted()
        payload = {
            "format": FORMAT,
            "format_version": FORMAT_VERSION,
            "package_version": __version__,
            "hyperparameters": self.hyperparameters,
            "nodes": [*self.parent_nodes, "EffectX", "EffectY"],
            "state_names": self.state_names,
            **self.preprocessing.to_json(),
            "cpds": {
                "parents": list(self.parent_nodes),
                "EffectX": self._effect_cpd[0].reshape(-1, self.n_effect_bins).tolist(),
                "EffectY": self._effect_cpd[1].reshape(-1, self.n_effect_bins).tolist(),
                "priors": {k: v.tolist() for k, v in self._priors.items()},
            },
            "config_counts": self._config_counts.tolist(),
            "training": {"rows": int(self.training_rows),
                         "fingerprint": self.training_fingerprint},
        }
        payload["checksum"] = _checksum(payload)
        return payload

    @classmethod
    def from_dict(cls, data: dict, source: str = "model") -> AffordanceNetwork:
        """A network from to_dict() output; refuses another format, version or a bad checksum."""
        if not isinstance(data, dict) or data.get("format") != FORMAT:
            raise ModelError(f"{source} is not an icub-aff-sim affordance network")
        version = data.get("format_version")
        if version != FORMAT_VERSION:
            raise ModelError(f"{source} has model format version {version}; this icub-aff-sim "
                             f"reads version {FORMAT_VERSION}: retrain it (icub-aff-sim evaluate)")
        body = {k: v for k, v in data.items() if k != "checksum"}
        if data.get("checksum") != _checksum(body):
            raise ModelError(f"{source} fails its checksum: it was modified after it was saved; "
                             "delete it and retrain")
        try:
            hp = data["hyperparameters"]
            net = cls(int(hp["n_components"]), int(hp["component_bins"]),
                      tuple(hp["effect_edges"]), tuple(hp["actions"]))
            k, nb = net.n_components, net.n_effect_bins
            net.preprocessing = Preprocessing.from_json(data, k, net.component_bins)
            shape = (*net.parent_shape, nb)
            net._effect_cpd = np.stack([np.asarray(data["cpds"][n], dtype=np.float64).reshape(shape)
                                        for n in ("EffectX", "EffectY")])
            net._priors = {n: np.asarray(data["cpds"]["priors"][n], dtype=np.float64)
                           for n in net.parent_nodes}
            net._config_counts = np.asarray(data["config_counts"], dtype=np.int64).reshape(-1)
            if net._config_counts.size != int(np.prod(net.parent_shape)):
                raise ValueError("config_counts has the wrong size")
            net.training_rows = int(data["training"]["rows"])
            net.training_fingerprint = str(data["training"]["fingerprint"])
        except (KeyError, TypeError, ValueError) as exc:
            raise ModelError(f"{source} is malformed: {exc}") from None
        net._fitted = True
        return net

    def save(self, path: Path) -> Path:
        """Write the network as JSON, atomically."""
        text = json.dumps(self.to_dict(), indent=1, allow_nan=False)
        atomic_write_bytes(Path(path), text.encode())
        return Path(path)

    @classmethod
    def load(cls, path: Path) -> AffordanceNetwork:
        """Read a network saved by save(); a missing, foreign, tampered or wrong-version
        file is refused with a ModelError naming it."""
        path = Path(path)
        try:
            data = json.loads(path.read_text())
        except OSError as exc:
            raise ModelError(f"cannot read model {path}: {exc.strerror}") from None
        except (json.JSONDecodeError, UnicodeDecodeError) as exc:
            raise ModelError(f"model {path} is not valid JSON: {exc}") from None
        return cls.from_dict(data, source=f"model {path}")
