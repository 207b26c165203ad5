"""The reader registry: one plugin class per source format, chosen by name or extension.

A reader is a subclass of :class:`Reader` that names its format and file extensions and
opens a file as a :class:`~railldv.io.base.Source`; defining the class registers it.
:func:`reader_for` picks the reader of a file from the mapping's ``format`` or, without
one, from the file's extension; when several readers claim it (MATLAB v7.2 and v7.3 share
``mat`` and ``.mat``), each one's :meth:`Reader.sniff` looks at the file.

The built-in readers live in :mod:`railldv.io.builtin`. Other packages add theirs through
the entry-point group ``railldv.readers`` (:data:`ENTRY_POINT_GROUP`); the entry points
are loaded once, on the first lookup, and one that fails to import stops every lookup with
a :class:`~railldv.errors.ConfigError` naming it.
"""

from __future__ import annotations

import importlib
import importlib.metadata
import re
import types
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, ClassVar

from railldv.errors import ConfigError, RecordingError

if TYPE_CHECKING:
    from railldv.io.base import Source
    from railldv.io.mapping import ImportMapping

#: The entry-point group third-party readers register under.
ENTRY_POINT_GROUP = "railldv.readers"
_NAME = re.compile(r"[a-z][a-z0-9_.-]*")
_BUILTINS = "railldv.io.builtin"


class Reader:
    """A source format: its name in mappings, its file extensions and how to open a file.

    Subclasses set :attr:`name` (and :attr:`extensions`) and implement :meth:`open`;
    defining the subclass registers it. A subclass that sets no ``name`` of its own is a
    shared base and is not registered.
    """

    #: The format's name, the mapping's ``format`` value (lower case, e.g. ``"csv"``).
    name: ClassVar[str] = ""
    #: Tells apart readers of one format (``"7.2"``, ``"7.3"`` for ``mat``); may be empty.
    version: ClassVar[str] = ""
    #: File extensions, with the dot (``(".csv", ".txt")``); case is ignored.
    extensions: ClassVar[tuple[str, ...]] = ()
    #: One line for listings and error messages.
    description: ClassVar[str] = ""

    def __init_subclass__(cls, **kwargs: object) -> None:
        super().__init_subclass__(**kwargs)
        if cls.__dict__.get("name"):
            register_reader(cls)

    @classmethod
    def sniff(cls, path: Path) -> bool:
        """Whether ``path`` (an existing file) looks like this reader's; cheap, no parse.

        Asked only when several readers claim a file; the default says yes.
        """
        return True

    @classmethod
    def open(cls, path: Path, mapping: ImportMapping | None = None) -> Source:
        """Open ``path`` for import; ``mapping`` is the whole import mapping (options)."""
        raise NotImplementedError

    @classmethod
    def label(cls) -> str:
        """``name`` with its version, for messages (``"mat 7.3"``)."""
        return f"{cls.name} {cls.version}" if cls.version else cls.name


_ABSTRACT_OPEN = Reader.open.__func__  # type: ignore[attr-defined]
_READERS: dict[tuple[str, str], type[Reader]] = {}


@dataclass
class _Plugins:
    """What loading the entry points found: done once, errors kept for every lookup."""

    loaded: bool = False
    errors: list[str] = field(default_factory=list)


_PLUGINS = _Plugins()


def register_reader(cls: type[Reader]) -> type[Reader]:
    """Add ``cls`` to the registry (done by defining a :class:`Reader` subclass); return it.

    Raises
    ------
    ConfigError
        The name is not lower-case letters, digits and ``_.-``; an extension lacks its
        dot; ``open`` is not implemented; or another class already reads this format
        and version.
    """
    where = f"{cls.__module__}.{cls.__qualname__}"
    if not isinstance(cls.name, str) or not _NAME.fullmatch(cls.name):
        raise ConfigError(f"reader {where}: name {cls.name!r} must be lower-case letters, "
                          "digits and _.- (it is the mapping's format value)")
    bad = [e for e in cls.extensions if not (isinstance(e, str) and e.startswith("."))]
    if isinstance(cls.extensions, str) or bad:
        raise ConfigError(f"reader {where}: extensions must be a tuple like ('.csv',), "
                          f"got {cls.extensions!r}")
    if getattr(cls.open, "__func__", None) is _ABSTRACT_OPEN:
        raise ConfigError(f"reader {where}: implement the classmethod open(path, mapping)")
    key = (cls.name, str(cls.version))
    known = _READERS.get(key)
    if known is not None and _where(known) != where:
        raise ConfigError(f"reader {where}: format {cls.label()!r} is already read by "
                          f"{_where(known)}; choose another name or version")
    _READERS[key] = cls  # the same class defined again (a reload) replaces itself
    return cls


def unregister_reader(cls: type[Reader]) -> None:
    """Remove ``cls`` from the registry (for a plugin that is being replaced)."""
    key = (cls.name, str(cls.version))
    if _READERS.get(key) is cls:
        del _READERS[key]


def _where(cls: type) -> str:
    return f"{cls.__module__}.{cls.__qualname__}"


def load_plugins() -> None:
    """Import the ``railldv.readers`` entry points, once; later calls only re-raise.

    Raises
    ------
    ConfigError
        An entry point failed to import or names no :class:`Reader` subclass.
    """
    if not _PLUGINS.loaded:
        _PLUGINS.loaded = True
        for entry in importlib.metadata.entry_points(group=ENTRY_POINT_GROUP):
            problem = _load(entry)
            if problem:
                _PLUGINS.errors.append(problem)
    if _PLUGINS.errors:
        raise ConfigError("; ".join(_PLUGINS.errors))


def _load(entry: importlib.metadata.EntryPoint) -> str | None:
    dist = getattr(entry, "dist", None)
    origin = f" from {dist.name} {dist.version}" if dist is not None else ""
    what = f"reader plugin {entry.name!r} ({ENTRY_POINT_GROUP}: {entry.value}{origin})"
    try:
        loaded = entry.load()
    except Exception as exc:  # a broken plugin may raise anything on import
        return (f"{what} failed to import: {type(exc).__name__}: {exc}; fix or uninstall "
                "that package")
    if isinstance(loaded, type) and issubclass(loaded, Reader) and loaded.name:
        register_reader(loaded)  # registered on definition already; a no-op then
        return None
    if isinstance(loaded, types.ModuleType) and any(
            r.__module__ == loaded.__name__ for r in _READERS.values()):
        return None  # a module: its Reader classes registered themselves on import
    return (f"{what} names {loaded!r}, neither a railldv.io.Reader subclass with a name nor "
            "a module defining one")


def readers() -> list[type[Reader]]:
    """Every registered reader: the built-ins first, then plugins, in registration order."""
    importlib.import_module(_BUILTINS)
    load_plugins()
    return list(_READERS.values())


def formats() -> list[str]:
    """The registered format names, sorted (the values a mapping's ``format`` may take)."""
    return sorted({r.name for r in readers()})


def _extensions() -> str:
    return ", ".join(sorted({e.lower() for r in readers() for e in r.extensions}))


def _candidates(path: Path, fmt: str | None) -> list[type[Reader]]:
    every = readers()
    if fmt is not None:
        found = [r for r in every if r.name == fmt]
        if not found:
            raise ConfigError(f"unknown source format {fmt!r}; registered formats: "
                              f"{', '.join(formats())} (others come as {ENTRY_POINT_GROUP} "
                              "plugins)")
        return found
    suffix = path.suffix.lower()
    found = [r for r in every if suffix in {e.lower() for e in r.extensions}]
    if not found:
        raise RecordingError(f"{path}: unknown source format {path.suffix!r}; use one of "
                             f"{_extensions()} or set format in the mapping (one of "
                             f"{', '.join(formats())})")
    return found


def format_of(path: str | Path, fmt: str | None = None) -> str:
    """The format name for ``path``: ``fmt`` if given, else from the extension.

    The file is looked at only when readers of different formats claim its extension.
    """
    found = _candidates(Path(path), fmt)
    if len({r.name for r in found}) == 1:
        return found[0].name
    return reader_for(path, fmt).name


def reader_for(path: str | Path, fmt: str | None = None) -> type[Reader]:
    """The reader of ``path``: by format name ``fmt``, else by extension; sniffed if several.

    Raises
    ------
    RecordingError
        No such file, an unknown extension, or no candidate recognises the file.
    ConfigError
        ``fmt`` names no registered format.
    """
    path = Path(path)
    if not path.is_file():
        raise RecordingError(f"{path}: no such source file")
    found = _candidates(path, fmt)
    if len(found) == 1:
        return found[0]
    for reader in found:
        if _sniff(reader, path):
            return reader
    raise RecordingError(f"{path}: not a {' or '.join(r.label() for r in found)} file "
                         "(checked the content); give the right format in the mapping")


def _sniff(reader: type[Reader], path: Path) -> bool:
    try:
        return bool(reader.sniff(path))
    except OSError:
        return False
