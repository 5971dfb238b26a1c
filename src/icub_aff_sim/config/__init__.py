"""The experiment's config: TOML -> frozen, validated dataclasses, and the bounds they keep.

settings.py holds the dataclasses, bounds.py the limits and the checked counts of the
command line and environment, parse.py the validation of a TOML file, files.py the
config files (a path or a built-in experiment by name); their public
names (each module's ``__all__``) are the package's.
"""

from . import bounds, files, parse, settings
from .bounds import *  # noqa: F403
from .files import *  # noqa: F403
from .parse import *  # noqa: F403
from .settings import *  # noqa: F403

__all__ = [*bounds.__all__, *files.__all__, *parse.__all__, *settings.__all__]
