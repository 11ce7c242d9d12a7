"""The one directory the explorer may read tables from, fixed when it starts.

The page never sends a path: it picks a name from :meth:`TableDirectory.names` (the MERL
``.binary``, ``.csv`` and ``.npz`` files under the directory, at most :data:`MAX_DEPTH`
folders down and :data:`MAX_TABLES` of them), and :meth:`TableDirectory.resolve` turns a name
back into a path only if it is one of those files and its real path (symbolic links
followed) is still inside the directory. Anything else is a :class:`PathRefused`.

Examples
--------
>>> import pathlib, tempfile
>>> root = pathlib.Path(tempfile.mkdtemp())
>>> _ = (root / "a.csv").write_text("x")
>>> d = TableDirectory(root)
>>> d.names()
['a.csv']
>>> d.resolve("../a.csv")
Traceback (most recent call last):
...
brdfviz.explorer.tables.PathRefused: '../a.csv' is not a table of the explorer's directory ...
"""

import os

from ..errors import InputError

__all__ = ["TableDirectory", "PathRefused", "TABLE_SUFFIXES", "MAX_TABLES", "MAX_DEPTH"]

TABLE_SUFFIXES = (".binary", ".csv", ".npz")
MAX_TABLES = 500            #: tables listed at most
MAX_DEPTH = 3               #: folders below the directory that are searched
LISTING_AGE_S = 2.0         #: a listing is reused for this long (seconds)


class PathRefused(InputError):
    """A name that is not one of the directory's tables (outside it, or not a table)."""


class TableDirectory:
    """The tables under ``root`` (see the module docstring); ``root=None``: no tables."""

    def __init__(self, root):
        self._listed = None             # (time, listing) of the last look
        if root is None:
            self.root = None
            return
        root = os.fspath(root)
        if not os.path.isdir(root):
            what = "does not exist" if not os.path.exists(root) else "is not a directory"
            raise InputError(f"table directory {root} {what}; give a directory of MERL "
                             f".binary, .csv or .npz tables")
        self.root = os.path.realpath(root)

    def names(self):
        """Sorted names (relative paths with '/') of the tables, as the page shows them."""
        return sorted(self.listing())

    def listing(self, max_age=LISTING_AGE_S):
        """``{name: absolute real path}`` of the tables (the directory is looked at again
        when the last look is older than ``max_age`` seconds)."""
        if self.root is None:
            return {}
        import time
        now = time.monotonic()
        if self._listed is None or now - self._listed[0] > max_age:
            self._listed = (now, self._walk())
        return dict(self._listed[1])

    def _walk(self):
        out = {}
        for top, dirs, files in os.walk(self.root):
            depth = os.path.relpath(top, self.root).count(os.sep) + (top != self.root)
            dirs[:] = sorted(d for d in dirs if not d.startswith(".")) if depth < MAX_DEPTH \
                else []
            for f in sorted(files):
                if f.lower().endswith(TABLE_SUFFIXES) and not f.startswith("."):
                    full = os.path.join(top, f)
                    real = os.path.realpath(full)
                    if self._inside(real) and os.path.isfile(real):
                        out[os.path.relpath(full, self.root).replace(os.sep, "/")] = real
                    if len(out) >= MAX_TABLES:
                        return out
        return out

    def _inside(self, real):
        return os.path.commonpath([self.root, real]) == self.root

    def resolve(self, name):
        """The absolute path of the table ``name`` of :meth:`names`, else :class:`PathRefused`."""
        where = self.root or "(none: start with --tables DIR)"
        if not isinstance(name, str) or self.root is None:
            raise PathRefused(f"{name!r} is not a table of the explorer's directory {where}")
        real = self.listing(max_age=0).get(name)     # what is there now
        if real is None or not self._inside(os.path.realpath(real)):
            raise PathRefused(f"{name!r} is not a table of the explorer's directory {where}; "
                              f"choose one of its {TABLE_SUFFIXES} files")
        return real
