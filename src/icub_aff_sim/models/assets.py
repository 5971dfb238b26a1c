"""Where model files live: assets/ in the package (the repository's assets/), iCub meshes in icub-models.

Nothing here steps physics. The iCub MJCF in ``assets/icub_mjcf/`` names its meshes by
file name only; at load time we point MuJoCo's mesh directory at the STL files that the
``icub-models`` package installs, so no mesh is ever copied into this repository.
"""

from __future__ import annotations

import os
import re
from functools import cache
from pathlib import Path

from ..core.errors import AssetError

INSTALL_HINT = "install it with `pip install icub-models` (it is a dependency of icub-aff-sim)"

#: The iCub description this model is derived from (kinematics, limits, inertias).
ICUB_ROBOT = "iCubGazeboV2_5"
#: The separate hand model with finger joints that is attached at ``l_hand``.
ICUB_HAND = "left_hand_mk3"


def _package_root() -> Path:
    return Path(__file__).resolve().parents[1]


def data_path(name: str) -> Path:
    """A file of the package's data (``icub_aff_sim/data/<name>``)."""
    return _package_root() / "data" / name


def data_rows(name: str) -> list[dict[str, str]]:
    """The rows of the package's CSV data file ``name``, by header; lines that start with
    ``#`` are comments (where each table says where its numbers come from)."""
    import csv

    lines = data_path(name).read_text().splitlines()
    return list(csv.DictReader(line for line in lines if not line.startswith("#")))


def assets_dir() -> Path:
    """The MJCF assets: ``icub_aff_sim/assets`` (or ``$ICUB_AFF_SIM_ASSETS`` when set).

    In a checkout ``src/icub_aff_sim/assets`` is a link to the repository's ``assets/``;
    a wheel or an sdist carries the files themselves, so an installed package needs no
    checkout."""
    env = os.environ.get("ICUB_AFF_SIM_ASSETS")
    path = Path(env) if env else _package_root() / "assets"
    if not (path / "icub_mjcf").is_dir():
        where = ("ICUB_AFF_SIM_ASSETS" if env else
                 "the installed package (reinstall icub-aff-sim; in a checkout, "
                 "src/icub_aff_sim/assets links to assets/)")
        raise AssetError(f"assets folder not found at {path}: fix {where}, or set "
                         "ICUB_AFF_SIM_ASSETS to an assets/ folder holding icub_mjcf/")
    return path


def icub_mjcf_dir() -> Path:
    return assets_dir() / "icub_mjcf"


def tools_dir() -> Path:
    return assets_dir() / "tools"


def objects_dir() -> Path:
    return assets_dir() / "objects"


@cache
def icub_share_dir() -> Path:
    """``share/iCub`` of the installed icub-models package."""
    try:
        import icub_models
    except ImportError:
        raise AssetError(f"the icub-models package is not installed; {INSTALL_HINT}") from None
    try:
        urdf = Path(icub_models.get_model_file(ICUB_ROBOT))
    except Exception as exc:  # the package raises plain exceptions for missing models
        raise AssetError(f"icub-models has no {ICUB_ROBOT} model ({exc}); {INSTALL_HINT}") from None
    share = urdf.parents[2]
    if not (share / "meshes" / "simmechanics").is_dir():
        raise AssetError(f"icub-models meshes not found under {share}; {INSTALL_HINT}")
    return share


def icub_mesh_dir() -> Path:
    """Folder of the iCub STL meshes (``share/iCub/meshes/simmechanics``)."""
    return icub_share_dir() / "meshes" / "simmechanics"


def icub_mesh(name: str) -> Path:
    """The STL file of the iCub mesh ``name`` (as the URDF names it, without ``.stl``)."""
    return icub_mesh_dir() / f"{name}.stl"


def icub_urdf(robot: str) -> Path:
    """Path of the URDF of ``robot`` (e.g. ``iCubGazeboV2_5`` or ``left_hand_mk3``)."""
    path = icub_share_dir() / "robots" / robot / "model.urdf"
    if not path.is_file():
        raise AssetError(f"icub-models has no model {robot!r} at {path}; {INSTALL_HINT}")
    return path


def icub_urdf_for_mujoco(robot: str, discard_visual: bool = True) -> str:
    """The URDF text of ``robot``, made loadable by MuJoCo.

    The ``package://iCub/meshes/simmechanics/`` prefix is stripped and a ``<mujoco>``
    block points the compiler at the installed meshes and keeps every link as a body.
    """
    text = icub_urdf(robot).read_text()
    text = text.replace("package://iCub/meshes/simmechanics/", "")
    block = (
        f'<mujoco><compiler meshdir="{icub_mesh_dir()}" strippath="true" fusestatic="false" '
        f'discardvisual="{str(discard_visual).lower()}"/></mujoco>'
    )
    text, n = re.subn(r"(<robot[^>]*>)", lambda m: m.group(1) + block, text, count=1)
    if n != 1:
        raise AssetError(f"{icub_urdf(robot)} has no <robot> element")
    return text


def fingerprint(modules: tuple[str, ...], dists: tuple[str, ...], data: tuple[str, ...] = (),
                numerics: bool = False) -> str:
    """A digest of the code of this package's ``modules`` (paths under icub_aff_sim
    without ``.py``, e.g. ``sim/trial``; a subpackage, e.g. ``sim``, stands for all its
    modules), its package ``data`` files (names under icub_aff_sim/data), every MJCF file under
    :func:`assets_dir`, the installed versions of ``dists`` and, with ``numerics``, the
    process's numeric kernels and platform (numerics.NumericsStatus.identity): what a
    stage's results depend on beyond its config. 16 hex digits."""
    import hashlib
    from importlib import metadata

    h = hashlib.sha256()
    files = []
    for name in modules:
        path = _package_root() / name
        files += sorted(path.glob("*.py")) if path.is_dir() else [path.with_suffix(".py")]
    files += [data_path(name) for name in data]
    files += sorted(assets_dir().glob("*/*.xml"))
    for path in files:
        h.update(path.name.encode() + b"\0" + path.read_bytes() + b"\0")
    for dist in dists:
        try:
            h.update(f"{dist} {metadata.version(dist)}\0".encode())
        except metadata.PackageNotFoundError:
            h.update(f"{dist} none\0".encode())
    if numerics:
        from ..core.numerics import status

        h.update(f"numerics {status().identity()}\0".encode())
    return h.hexdigest()[:16]
