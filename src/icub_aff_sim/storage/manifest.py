"""A run's manifest (``manifest.json``): what a run holds and what made it, versioned.

One schema for every kind of run (a simulated campaign or an import of the published
dataset), with a ``format_version`` checked on every open: a newer or unknown version,
or a file that is not a JSON object, is refused in one line. Version 1 manifests (a
campaign's and an import's, two schemas) are read as version 2, and the next writer
rewrites them so.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from pathlib import Path

from .. import __version__
from ..core.errors import DatasetError

#: Version of the manifest schema (and of the run layout it describes).
FORMAT_VERSION = 2
#: Versions this code reads: 1 is upgraded on the next write.
READABLE_VERSIONS = (1, 2)
KINDS = ("campaign", "published")
TRIAL_UNITS = "positions and effects in the iCub root frame [m]"


@dataclass(frozen=True)
class Manifest:
    """What a run holds and what made it (``manifest.json``).

    ``config_hash`` identifies the experiment: a campaign's config digest, or a digest
    of the imported files; a run is never mixed with another experiment.
    """

    kind: str  # "campaign" or "published"
    experiment: str
    config_hash: str
    trials: int  # trials the run is meant to hold
    config: dict | None = None  # the resolved experiment config (campaigns)
    source: dict | None = None  # where imported data came from: dir, file digests, counts
    #: what simulated the trials (campaigns: trial.simulator_fingerprint(), the physics'
    #: code, assets and library versions); None for imports and version 1 manifests
    simulator: str | None = None
    package: str = "icub-aff-sim"
    package_version: str = __version__
    format_version: int = FORMAT_VERSION
    trial_columns_units: str = TRIAL_UNITS

    def as_json(self) -> dict:
        return {"format_version": self.format_version, **asdict(self)}  # the version first

    @classmethod
    def from_json(cls, raw, where: Path) -> Manifest:
        """Validate a parsed manifest; version 1 (either of its two schemas) is upgraded."""
        if not isinstance(raw, dict):
            raise DatasetError(f"{where} is not a run manifest (a JSON object); got a JSON "
                               f"{type(raw).__name__}: move it away or choose another --out")
        version = raw.get("format_version")
        if isinstance(version, bool) or not isinstance(version, int) or version not in READABLE_VERSIONS:
            newer = isinstance(version, int) and not isinstance(version, bool) and version > FORMAT_VERSION
            why = ("a newer icub-aff-sim wrote it: upgrade the package" if newer
                   else "an unknown version")
            raise DatasetError(f"{where} has manifest format version {version!r}; this "
                               f"icub-aff-sim {__version__} reads {', '.join(map(str, READABLE_VERSIONS))} "
                               f"({why})")
        if version == 1:
            raw = _upgrade_v1(raw)
        known = {f for f in cls.__dataclass_fields__}
        try:
            kwargs = {k: v for k, v in raw.items() if k in known}
            manifest = cls(**kwargs)
        except TypeError as exc:
            raise DatasetError(f"{where} is not a run manifest: {exc}") from None
        if manifest.kind not in KINDS or not isinstance(manifest.config_hash, str):
            raise DatasetError(f"{where} is not a run manifest: kind {manifest.kind!r}, config_hash "
                               f"{manifest.config_hash!r}")
        return manifest


def _upgrade_v1(raw: dict) -> dict:
    """The two version-1 schemas (a campaign's and an import's) as version 2."""
    if raw.get("source") == "published":
        trials = raw.get("trials") or {}
        return {
            "kind": "published", "experiment": "published",
            "config_hash": raw.get("config_hash"),
            "trials": int(sum(trials.values())) if isinstance(trials, dict) else 0,
            "source": {"dir": raw.get("source_dir"), "files": raw.get("files"),
                       "trials": trials, "views": raw.get("views")},
            "package_version": raw.get("package_version", "?"),
        }
    return {
        "kind": "campaign", "experiment": raw.get("experiment"),
        "config_hash": raw.get("config_hash"), "trials": raw.get("trials", 0),
        "config": raw.get("config"), "package_version": raw.get("package_version", "?"),
    }


__all__ = ["FORMAT_VERSION", "KINDS", "READABLE_VERSIONS", "Manifest"]
