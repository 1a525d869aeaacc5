"""kdsm: hair and fur that follow an animated character through a KDSM."""
from kdsm import _core  # noqa: F401

__version__ = _core.__version__
