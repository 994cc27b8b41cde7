"""Numba cache entries of geosim stamped with the source of every module a kernel imports.

Numba checks a cached function against its own file only. A kernel that calls (and
inlines) kernels of other files therefore keeps stale machine code when only those change:
the fused DE loop ``geosim.dem._loop_kernels.run_steps`` was measured 3× slower than its
freshly compiled self after ``_contact_kernels`` was rewritten, and a changed callee could
as well give wrong results. The locators installed here replace Numba's per-file stamp of
every cached function defined under ``geosim/`` with the SHA-256 of its module *and of
every geosim module that module imports, transitively* (:func:`import_closure`).

Why the import closure, and not one hash of all kernel files or of each folder: a Numba
kernel can only reach another function through its module's globals, and those come from
the module's own definitions and its imports; following the imports therefore finds every
file whose code can be compiled into the kernel, across packages (``geosim.interface``
inlines ``geosim.dem.law``) without a hand-kept table of which package uses which, and an
edit recompiles only the kernels that can see it (an FE kernel edit leaves the DE cache
alone). Imports are read from the source (``ast``), at any depth of the module, so the
closure errs on the side of too many files. Not seen: modules reached only through
``importlib`` or ``numba.extending`` registrations (geosim has none), and global values
that depend on the environment at import time (Numba's own stamp misses those too); and
``NUMBA_CACHE_LOCATOR_CLASSES``, if set, replaces these locators with the ones it names.

Importing this module installs the locators; each package with cached kernels
(``geosim.dem``, ``geosim.fem``, ``geosim.interface``) imports it first in its
``__init__``, so the locators are in place before any ``@njit(cache=True)`` runs.
``geosim/__init__.py`` does not, so that ``geosim --help`` does not import Numba.
"""

from __future__ import annotations

import ast
import functools
import hashlib
import logging
import os
import re
from pathlib import Path

log = logging.getLogger(__name__)

#: The package whose cached functions get closure stamps; functions elsewhere keep
#: Numba's own. A module global (read at each lookup) so that tests can point it at a
#: throw-away package.
ROOT = Path(__file__).resolve().parent

#: Bump to invalidate every geosim cache entry if the stamp's meaning changes.
STAMP_VERSION = 1


def _module_file(root: Path, dotted: str) -> Path | None:
    """The file of module ``dotted`` (``root.name`` first) under ``root``, or None."""
    parts = dotted.split(".")
    if parts[0] != root.name:
        return None
    base = root.joinpath(*parts[1:])
    for f in (base.with_suffix(".py"), base / "__init__.py"):
        if f.is_file():
            return f
    return None


def _module_name(root: Path, path: Path) -> tuple[str, bool]:
    """Dotted name of ``path`` under ``root``, and whether it is a package's ``__init__``."""
    rel = path.relative_to(root).with_suffix("")
    parts = [root.name, *rel.parts]
    is_pkg = parts[-1] == "__init__"
    return ".".join(parts[:-1] if is_pkg else parts), is_pkg


# A line that starts an import statement, with a parenthesised name list to its ``)``.
_IMPORT_LINE = re.compile(
    rb"^[ \t]*(?:from[ \t]+\.*[\w.]*[ \t]+import[ \t]*(?:\([^)]*\)|[^\n]*)|import[ \t][^\n]*)",
    re.M)
_IMPORT_WORD = re.compile(rb"\bimport\b")


def _import_nodes(source: bytes, filename: str) -> list[ast.stmt]:
    """Every import statement of ``source``, at any depth.

    Parsing a whole kernel module costs a few ms (some 40 ms for geosim's kernel files, at
    every import), so the lines that start an import are parsed alone; if any ``import``
    word of the file lies outside them (a compound line, a continuation, prose), or one of
    them does not parse, the whole module is parsed and walked instead.
    """
    nodes: list[ast.stmt] = []
    words = 0
    for m in _IMPORT_LINE.finditer(source):
        try:
            nodes.extend(ast.parse(m.group().strip()).body)
        except SyntaxError:
            break
        words += len(_IMPORT_WORD.findall(m.group()))
    else:
        if words == len(_IMPORT_WORD.findall(source)):
            return [n for n in nodes if isinstance(n, (ast.Import, ast.ImportFrom))]
    return [n for n in ast.walk(ast.parse(source, filename=filename))
            if isinstance(n, (ast.Import, ast.ImportFrom))]


@functools.cache
def _direct_imports(root: Path, path: Path, digest: bytes) -> tuple[Path, ...]:
    """Files under ``root`` that ``path`` imports anywhere in its source (``digest`` keys
    the memo to the content)."""
    name, is_pkg = _module_name(root, path)
    package = name if is_pkg else name.rpartition(".")[0]
    found: set[Path] = set()
    for node in _import_nodes(path.read_bytes(), str(path)):
        if isinstance(node, ast.Import):
            targets = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                anchor = package.split(".")
                anchor = anchor[: len(anchor) - (node.level - 1)]
                base = ".".join([*anchor, base] if base else anchor)
            # ``from pkg import name``: the submodule if ``name`` is one, else pkg itself.
            targets = []
            for a in node.names:
                sub = f"{base}.{a.name}"
                targets.append(sub if _module_file(root, sub) else base)
        else:
            continue
        for t in targets:
            f = _module_file(root, t)
            if f is not None:
                found.add(f)
    found.discard(path)
    return tuple(sorted(found))


@functools.cache
def _hash_file(path: Path, mtime_ns: int, size: int) -> bytes:
    """SHA-256 of a file's content; keyed by mtime and size so that an edit re-hashes."""
    return hashlib.sha256(path.read_bytes()).digest()


def _file_digest(path: Path) -> bytes:
    st = path.stat()
    return _hash_file(path, st.st_mtime_ns, st.st_size)


def import_closure(py_file: str | os.PathLike, root: Path | None = None) -> list[Path]:
    """``py_file`` and every module under ``root`` (default :data:`ROOT`) it imports,
    directly or through other such modules; sorted."""
    root = (root or ROOT).resolve()
    start = Path(py_file).resolve()
    seen = {start}
    todo = [start]
    while todo:
        f = todo.pop()
        for g in _direct_imports(root, f, _file_digest(f)):
            if g not in seen:
                seen.add(g)
                todo.append(g)
    return sorted(seen)


def source_stamp(py_file: str | os.PathLike, root: Path | None = None) -> tuple:
    """The cache stamp of functions defined in ``py_file``: SHA-256 of the relative names
    and contents of its :func:`import_closure`."""
    root = (root or ROOT).resolve()
    h = hashlib.sha256()
    for f in import_closure(py_file, root):
        h.update(str(f.relative_to(root)).encode() + b"\0")
        h.update(_file_digest(f))
    return ("geosim-closure", STAMP_VERSION, h.hexdigest())


def _under_root(py_file: str) -> bool:
    try:
        return Path(py_file).resolve().is_relative_to(ROOT.resolve())
    except (OSError, ValueError):
        return False


def install() -> bool:
    """Put the closure-stamped locators first in Numba's list; False if Numba lacks the
    API (then each function keeps Numba's own per-file stamp)."""
    try:
        from numba.core import caching

        bases = (caching.UserProvidedCacheLocator, caching.InTreeCacheLocator,
                 caching.UserWideCacheLocator)
        classes = caching.CacheImpl._locator_classes
    except (ImportError, AttributeError):  # pragma: no cover - other Numba versions
        log.warning("numba cache locators not found; geosim kernels keep per-file cache "
                    "stamps and may run stale code after an edit of a file they import")
        return False
    if any(getattr(c, "_geosim_closure", False) for c in classes):
        return True
    made = []
    for base in bases:
        def from_function(cls, py_func, py_file, _base=base):
            if not _under_root(py_file):
                return None
            return _base.from_function.__func__(cls, py_func, py_file)

        def get_source_stamp(self):
            return source_stamp(self._py_file)

        made.append(type(f"GeosimClosure{base.__name__}", (base,), {
            "_geosim_closure": True, "from_function": classmethod(from_function),
            "get_source_stamp": get_source_stamp}))
    classes[:0] = made
    return True


install()
