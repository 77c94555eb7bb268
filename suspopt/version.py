"""``suspopt.version.MODEL_VERSION``, the path the README documents; the value lives in
:mod:`suspopt._version`."""

from suspopt._version import MODEL_VERSION, __version__

__all__ = ["MODEL_VERSION", "__version__"]
