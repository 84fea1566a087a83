"""Output files: one table of formats, checks before any work, and atomic, all-or-nothing writes.

Every file twolink writes goes through here, so that a command

1. checks each output path before it starts working (:meth:`Outputs.add`): the
   path is not empty and not a directory, its extension is one of its
   format's (:data:`FORMATS`), and its folder exists and takes a new file
   (tried by creating the temporary file the output will be written to);
2. writes each file under that temporary name in the same folder
   (:meth:`Outputs.write`), and
3. only when every file is written renames them all into place
   (:meth:`Outputs.commit`). If anything fails first, the temporary files are
   removed and no output is left behind, complete or partial.

Errors are :class:`OutputError` (a ``ValueError``) and start with the name of
the option or parameter, e.g. ``--plot: the folder 'nodir' does not exist``.
:func:`atomic_write` is the one-file version, used by the library's own
writers (``Result.to_csv``, the plots, the GIF, the lab's screenshots).
"""

from __future__ import annotations

import dataclasses
import errno
import os
import tempfile
from pathlib import Path

__all__ = ["Format", "FORMATS", "OutputError", "Outputs", "check_file", "check_dir", "atomic_write"]


@dataclasses.dataclass(frozen=True)
class Format:
    """A kind of output file: what it is and the extensions that name it (lower case, with the dot)."""

    description: str
    extensions: tuple

    def names(self) -> str:
        """``".png, .svg or .pdf"``."""
        ext = list(self.extensions)
        return ext[0] if len(ext) == 1 else ", ".join(ext[:-1]) + " or " + ext[-1]


#: Every kind of output file, by the name the commands use for it.
FORMATS = {
    "csv": Format("CSV table", (".csv",)),
    "npz": Format("NumPy archive", (".npz",)),
    "figure": Format("matplotlib figure", (".png", ".svg", ".pdf")),
    "gif": Format("animated GIF", (".gif",)),
    "png": Format("PNG image", (".png",)),
    "json": Format("JSON document", (".json",)),
}


class OutputError(ValueError):
    """An output path that cannot be used, or a file that could not be written; names the option."""


def _reason(exc: OSError) -> str:
    return exc.strerror or str(exc) or type(exc).__name__


def _as_path(option: str, path) -> Path:
    if isinstance(path, bytes):
        path = os.fsdecode(path)
    if not isinstance(path, (str, os.PathLike)):
        raise OutputError(f"{option} must be a file path, got {path!r}")
    text = os.fspath(path)
    if not text.strip():
        raise OutputError(f"{option}: the path is empty")
    if "\0" in text:
        raise OutputError(f"{option}: the path {text!r} contains a NUL character")
    return Path(text)


def _probe_folder(option: str, folder: Path, label: str) -> None:
    """Check that ``folder`` exists, is a folder and takes a new file (by making and removing one)."""
    try:
        if not folder.exists():
            raise OutputError(f"{option}: the folder {str(folder)!r}{label} does not exist")
        if not folder.is_dir():
            raise OutputError(f"{option}: {str(folder)!r}{label} is not a folder")
        fd, tmp = tempfile.mkstemp(dir=folder, prefix=".twolink-", suffix=".probe")
    except OutputError:
        raise
    except OSError as exc:
        raise OutputError(f"{option}: cannot write in the folder {str(folder)!r}{label}: {_reason(exc)}") from None
    os.close(fd)
    os.unlink(tmp)


def check_file(option: str, path, kind: str) -> Path:
    """Check an output file path before any work; returns it as a Path.

    Parameters
    ----------
    option : str
        Name for messages (``"--csv"``).
    path : str or os.PathLike
        The file to write.
    kind : str
        A key of :data:`FORMATS`; the path's extension must be one of its.

    Raises
    ------
    OutputError
        If the path is empty, is a directory, has another extension, or its
        folder does not exist or cannot take a new file.
    """
    fmt = FORMATS[kind]
    p = _as_path(option, path)
    text = os.fspath(path)
    if text.endswith(("/", os.sep)) or p.is_dir():
        raise OutputError(f"{option}: {text!r} is a folder; give a file name ending in {fmt.names()}")
    if p.suffix.lower() not in fmt.extensions:
        raise OutputError(f"{option} must name a {fmt.names()} file ({fmt.description}), got {text!r}")
    _probe_folder(option, p.parent, "")
    return p


def check_dir(option: str, path) -> Path:
    """Check an output folder before any work: an existing, writable folder, or one that can be created.

    A folder that does not exist yet is fine when its parent exists and
    takes new entries; it is created when the first file is written.

    Raises
    ------
    OutputError
        Naming ``option``.
    """
    p = _as_path(option, path)
    if p.exists():
        if not p.is_dir():
            raise OutputError(f"{option}: {os.fspath(path)!r} exists and is not a folder")
        _probe_folder(option, p, "")
    else:
        parent = p.parent
        if not parent.is_dir():
            raise OutputError(f"{option}: cannot create the folder {os.fspath(path)!r}: its parent "
                              f"{str(parent)!r} does not exist")
        _probe_folder(option, parent, " (the parent of the new folder)")
    return p


_UMASK = None


def _file_mode() -> int:
    """The mode a plain ``open(path, "w")`` would give a new file (0o666 less the umask)."""
    global _UMASK
    if _UMASK is None:
        _UMASK = os.umask(0o022)
        os.umask(_UMASK)
    return 0o666 & ~_UMASK


@dataclasses.dataclass
class _Planned:
    path: Path
    tmp: Path
    written: bool = False


class Outputs:
    """A command's output files: checked when added, written under temporary names, renamed all at once.

    Use it as a context manager; leaving the block without :meth:`commit`
    (an exception, a refused run) removes every temporary file.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> d = pathlib.Path(tempfile.mkdtemp())
    >>> with Outputs() as out:
    ...     out.add("--csv", d / "run.csv", "csv")
    ...     out.write("--csv", lambda tmp: tmp.write_text("t,q1\\n0,0\\n"))
    ...     out.commit()
    >>> sorted(p.name for p in d.iterdir())
    ['run.csv']
    """

    def __init__(self):
        self._planned: dict[str, _Planned] = {}

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.discard()
        return False

    def __contains__(self, option: str) -> bool:
        return option in self._planned

    def path(self, option: str) -> Path:
        """The final path of an added output."""
        return self._planned[option].path

    def add(self, option: str, path, kind: str) -> Path | None:
        """Check an output and reserve its temporary file; ``None`` (option not given) is skipped.

        Raises
        ------
        OutputError
            As :func:`check_file`, or if two options name the same file.
        """
        if path is None:
            return None
        p = check_file(option, path, kind)
        for other, planned in self._planned.items():
            if os.path.abspath(planned.path) == os.path.abspath(p):
                raise OutputError(f"{option} and {other} name the same file {str(p)!r}")
        self._planned[option] = _Planned(p, self._reserve(option, p))
        return p

    def add_in(self, option: str, folder: Path, name: str, kind: str) -> Path:
        """Add the file ``name`` in an output folder (checked with :func:`check_dir`), creating the folder."""
        folder = Path(folder)
        try:
            folder.mkdir(parents=False, exist_ok=True)
        except OSError as exc:
            raise OutputError(f"{option}: cannot create the folder {str(folder)!r}: {_reason(exc)}") from None
        return self.add(f"{option} ({name})", folder / name, kind)

    @staticmethod
    def _reserve(option: str, p: Path) -> Path:
        try:
            fd, tmp = tempfile.mkstemp(dir=p.parent, prefix=f".{p.stem}.", suffix=f".part{p.suffix}")
        except OSError as exc:
            raise OutputError(f"{option}: cannot write in the folder {str(p.parent)!r}: {_reason(exc)}") from None
        os.close(fd)
        return Path(tmp)

    def write(self, option: str, writer) -> None:
        """Write an output: ``writer(tmp_path)`` writes the whole file to the temporary path it is given.

        Raises
        ------
        OutputError
            If the writer fails with an ``OSError`` (a full disk, say); the
            message names the option and the final path.
        """
        planned = self._planned[option]
        try:
            writer(planned.tmp)
        except OSError as exc:
            raise OutputError(f"{option}: cannot write {str(planned.path)!r}: {_reason(exc)}") from None
        planned.written = True

    def drop(self, option: str) -> None:
        """Give up one output (its temporary file is removed); the others can still be committed."""
        planned = self._planned.pop(option, None)
        if planned is not None:
            _unlink(planned.tmp)

    def commit(self) -> list[Path]:
        """Rename every written file into place; returns the final paths.

        Raises
        ------
        OutputError
            If an added output was not written, or a rename fails (then the
            files already renamed are removed again).
        """
        missing = [o for o, p in self._planned.items() if not p.written]
        if missing:
            raise OutputError(f"{missing[0]}: the output was not written")
        placed = []
        mode = _file_mode()
        try:
            for option, planned in self._planned.items():
                try:
                    os.chmod(planned.tmp, mode)
                    os.replace(planned.tmp, planned.path)
                except OSError as exc:
                    raise OutputError(f"{option}: cannot write {str(planned.path)!r}: {_reason(exc)}") from None
                placed.append(planned.path)
        except OutputError:
            for p in placed:
                _unlink(p)
            raise
        paths = [p.path for p in self._planned.values()]
        self._planned.clear()
        return paths

    def discard(self) -> None:
        """Remove every temporary file not yet renamed into place."""
        for planned in self._planned.values():
            _unlink(planned.tmp)
        self._planned.clear()


def _unlink(p: Path) -> None:
    try:
        os.unlink(p)
    except OSError:
        pass


def atomic_write(path, writer) -> Path:
    """Write one file all at once: ``writer(tmp)`` fills a temporary file beside ``path``, then it is renamed.

    Any extension is accepted (the library's own writers take whatever
    name they are given); the temporary name keeps it, so writers that
    choose the format from the extension see the right one. If the writer
    fails, the temporary file is removed and the error propagates: no
    partial file is ever left under ``path``.

    Raises
    ------
    OSError
        If the folder cannot take the file, ``path`` is a folder, or the
        writer fails with one.
    """
    p = Path(os.fspath(path))
    if p.is_dir():
        raise IsADirectoryError(errno.EISDIR, "is a folder, not a file", str(p))
    fd, tmp = tempfile.mkstemp(dir=p.parent, prefix=f".{p.stem}.", suffix=f".part{p.suffix}")
    os.close(fd)
    try:
        writer(Path(tmp))
        os.chmod(tmp, _file_mode())
        os.replace(tmp, p)
    except BaseException:
        _unlink(Path(tmp))
        raise
    return p
