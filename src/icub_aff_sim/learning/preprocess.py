"""The network's preprocessing: shape features -> z-score -> PCA per block -> component bins.

The 24 features of a row (12 of the manipulator, 12 of the object) are z-scored with
the training statistics, projected on each block's principal components (scikit-learn,
imported only to fit) and cut into equal-frequency bins (the median for 2 bins), as the
paper's network reads them (docs/reference.md section 6).
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from ..core.errors import ModelError

N_FEATURES = 12  # per block: the 12 network descriptors


def as_matrix(x: npt.ArrayLike, name: str, width: int) -> np.ndarray:
    """``x`` as a finite (n, width) float64 array, refused with a ModelError otherwise."""
    a = np.asarray(x, dtype=np.float64)
    if a.ndim != 2 or a.shape[1] != width:
        raise ModelError(f"{name} must be an (n, {width}) array, got shape {a.shape}")
    if not np.isfinite(a).all():
        raise ModelError(f"{name} holds NaN or infinite values")
    return a


class Preprocessing:
    """The fitted z-score, PCA bases and component bin edges of a network.

    ``mean``, ``std``: (24,) training statistics; ``pca_mean`` (2, 12) and
    ``pca_components`` (2, k, 12): each block's PCA; ``component_edges`` (2k, bins - 1).
    """

    def __init__(self, mean: np.ndarray, std: np.ndarray, pca_mean: np.ndarray,
                 pca_components: np.ndarray, component_edges: np.ndarray | None = None) -> None:
        self.mean, self.std = mean, std
        self.pca_mean, self.pca_components = pca_mean, pca_components
        self.component_edges = component_edges
        self._affine = None  # z-score + PCA as one affine map, built on first use

    @property
    def n_components(self) -> int:
        return self.pca_components.shape[1]

    @classmethod
    def fit(cls, h: np.ndarray, o: np.ndarray, n_components: int,
            component_bins: int) -> Preprocessing:
        """Fit on training features (n, 12) of each block: the statistics, the PCA bases and
        the equal-frequency edges of the training rows' components."""
        from sklearn.decomposition import PCA

        x = np.hstack([h, o])
        mean = x.mean(axis=0)
        std = x.std(axis=0, ddof=1)
        std = np.where(std > 0, std, 1.0)  # a constant feature stays 0, as MATLAB zscore
        z = (x - mean) / std
        means, bases = [], []
        for block in (z[:, :N_FEATURES], z[:, N_FEATURES:]):
            pca = PCA(n_components=n_components, svd_solver="full").fit(block)
            means.append(pca.mean_.astype(np.float64))
            bases.append(pca.components_.astype(np.float64))
        prep = cls(mean, std, np.ascontiguousarray(np.stack(means)),
                   np.ascontiguousarray(np.stack(bases)))
        comps = prep.components(h, o)
        quantiles = np.arange(1, component_bins) / component_bins
        prep.component_edges = np.quantile(comps, quantiles, axis=0).T.copy()  # (2k, bins-1)
        return prep

    def components(self, h: np.ndarray, o: np.ndarray) -> np.ndarray:
        """(n, 2k) continuous PCA components: manipulator block first, then object block."""
        k = self.n_components
        weights, offsets = self._projection()
        out = np.empty((len(h), 2 * k))
        tmp = np.empty(len(h))
        for b, x in enumerate((h, o)):
            # ((x - mean) / std - pca_mean) @ components.T, folded into x @ W + c and
            # summed feature by feature in a fixed order. Not a BLAS product: its result
            # depends on the row's position and memory alignment by an ulp, and copies
            # of one view sitting on the training median would then fall in either bin.
            xf = np.asfortranarray(x)
            for c in range(k):
                acc = np.full(len(x), offsets[b, c])
                for j in range(N_FEATURES):
                    np.multiply(xf[:, j], weights[b, j, c], out=tmp)
                    acc += tmp
                out[:, b * k + c] = acc
        return out

    def _projection(self) -> tuple[np.ndarray, np.ndarray]:
        """z-score and PCA of each block as one affine map: W (2, 12, k), c (2, k)."""
        if self._affine is None:
            weights, offsets = [], []
            for b in range(2):
                mean = self.mean[b * N_FEATURES:(b + 1) * N_FEATURES]
                std = self.std[b * N_FEATURES:(b + 1) * N_FEATURES]
                basis = self.pca_components[b]  # (k, 12)
                weights.append(np.ascontiguousarray((basis / std).T))
                # summed in a fixed order: a numpy reduction's order (and last ulp)
                # depends on the array's memory layout, which differs after a load
                shift = (mean / std + self.pca_mean[b]) * basis
                offset = np.zeros(self.n_components)
                for j in range(N_FEATURES):
                    offset -= shift[:, j]
                offsets.append(offset)
            self._affine = (np.stack(weights), np.stack(offsets))
        return self._affine

    def codes(self, comps: np.ndarray) -> np.ndarray:
        """(n, 2k) bin of each component: the number of edges strictly below the value (at
        or below an edge is the lower bin)."""
        codes = np.zeros(comps.shape, dtype=np.int64)
        for k in range(self.component_edges.shape[1]):
            codes += comps > self.component_edges[:, k]
        return codes

    def to_json(self) -> dict:
        """The ``zscore``, ``pca`` and ``component_edges`` sections of a model file."""
        return {
            "zscore": {"mean": self.mean.tolist(), "std": self.std.tolist()},
            "pca": {
                block: {"mean": self.pca_mean[i].tolist(),
                        "components": self.pca_components[i].tolist()}
                for i, block in enumerate(("manipulator", "object"))
            },
            "component_edges": self.component_edges.tolist(),
        }

    @classmethod
    def from_json(cls, data: dict, n_components: int, component_bins: int) -> Preprocessing:
        """The preprocessing of a model file's sections (KeyError, TypeError or ValueError
        when they are malformed)."""
        k = n_components
        return cls(
            np.asarray(data["zscore"]["mean"], dtype=np.float64).reshape(2 * N_FEATURES),
            np.asarray(data["zscore"]["std"], dtype=np.float64).reshape(2 * N_FEATURES),
            np.stack([np.asarray(data["pca"][b]["mean"], dtype=np.float64).reshape(N_FEATURES)
                      for b in ("manipulator", "object")]),
            np.stack([np.asarray(data["pca"][b]["components"], dtype=np.float64)
                      .reshape(k, N_FEATURES) for b in ("manipulator", "object")]),
            np.asarray(data["component_edges"], dtype=np.float64).reshape(2 * k,
                                                                          component_bins - 1),
        )


__all__ = ["N_FEATURES", "Preprocessing", "as_matrix"]
