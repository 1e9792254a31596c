"""The installed versions a record or a page names: {package: version or None}, and python's."""
import platform
from importlib import metadata


def of(names):
    out = {}
    for name in names:
        try:
            out[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            out[name] = None
    out["python"] = platform.python_version()
    return out
