"""Trained networks cached in a run (RUN/models/<name>.json), reused by fingerprint.

A cached network is reused only when its training fingerprint (the sha256 of its exact
training rows and hyper-parameters, network.training_fingerprint) matches the rows asked
for; otherwise it is trained and saved.
"""

from __future__ import annotations

from pathlib import Path

from ..core.errors import ModelError
from ..storage.rundir import RunDir, as_run
from .network import AffordanceNetwork, training_fingerprint
from .rows import AffordanceRows


def model_path(run_dir: Path | RunDir, name: str) -> Path:
    return as_run(run_dir).model(name)


def trained_network(run_dir: Path | RunDir, name: str, rows: AffordanceRows,
                    network_args: dict | None = None,
                    elsewhere: Path | None = None, save: bool = True) -> AffordanceNetwork:
    """The network trained on ``rows``, from RUN/models/<name>.json when that file was
    trained on exactly these rows with these hyper-parameters, else trained and saved.
    A tampered or wrong-version cached file is refused (ModelError), not overwritten.
    ``elsewhere``: a model file of another run, only read, used when it was trained on
    these very rows (one that does not load is passed over). ``save`` False: a network
    trained here is not kept (a run that cannot be written)."""
    net = AffordanceNetwork(**(network_args or {}))
    path = model_path(run_dir, name)
    wanted = training_fingerprint(*rows.arrays(), net.hyperparameters)
    if elsewhere is not None and Path(elsewhere).exists() and not path.exists():
        try:
            other = AffordanceNetwork.load(elsewhere)
        except ModelError:
            other = None
        if other is not None and other.training_fingerprint == wanted:
            return other
    if path.exists():
        cached = AffordanceNetwork.load(path)
        if cached.training_fingerprint == wanted:
            return cached
    net.fit(*rows.arrays())
    if save:
        net.save(as_run(run_dir).writable(path))
    return net


__all__ = ["model_path", "trained_network"]
