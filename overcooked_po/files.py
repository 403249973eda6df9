"""The one way this package writes and reads files.

Writing (:func:`atomic_write`, :class:`OutputFolder`): the final path is confined under an
output folder (names taken from data pass :func:`safe_name`, never joined as paths), content
goes to a temporary file in the same folder that is flushed to disk and renamed over the final
name on success; a failure removes what it started. An :class:`OutputFolder` keeps a manifest
of the files the package wrote in it (:data:`MANIFEST`), so that an overwrite replaces only
those, and only after the new output is complete (:meth:`OutputFolder.batch`).

Reading (:func:`open_regular`, :func:`read_bytes`, :func:`read_json`, :func:`read_toml`,
:func:`load_npz`): regular files only (FIFOs, devices, sockets, dangling links and link loops
are refused by name without blocking), with a size limit, a nesting-depth limit for JSON and
TOML, and a memory limit for declared array shapes checked before anything is allocated
(:func:`check_array_memory`, used by :func:`load_npz` and the restricted unpicklers).
"""

from __future__ import annotations

import errno
import gzip as _gzip
import io
import json
import math
import os
import secrets
import stat
import zipfile
from collections.abc import Iterable, Iterator
from contextlib import contextmanager
from fnmatch import fnmatch
from pathlib import Path
from typing import IO, Any

import numpy as np

from .core.errors import OutputError, OvercookedPOError

try:
    import tomllib
except ImportError:  # Python 3.10
    import tomli as tomllib

__all__ = [
    "MANIFEST", "MAX_ARRAY_BYTES", "MAX_BYTES", "MAX_DEPTH", "ReadError", "WriteError",
    "Batch", "OutputFolder", "atomic_write", "check_array_memory", "check_depth", "check_regular",
    "confined", "gunzip", "load_npz", "open_regular", "parse_json", "parse_toml",
    "read_bytes", "read_json", "read_text", "read_toml", "regular_files", "safe_name",
    "TEMP_SUFFIX", "os_error_reason", "sync_folder", "temp_file_beside",
    "write_bytes", "write_figure", "write_text",
]

#: The largest file a reader accepts unless told otherwise, in bytes (1 GiB).
MAX_BYTES = 2**30
#: The largest array (or sum of arrays of one file) a reader allocates, in bytes (1 GiB).
MAX_ARRAY_BYTES = 2**30
#: The deepest nesting of lists and objects a JSON or TOML reader accepts.
MAX_DEPTH = 64
#: The manifest of the files the package wrote in an output folder (inside that folder).
MANIFEST = ".overcooked_po-files.json"
#: Suffix of the temporary files the writers rename into place (``.<name>.<random>.partial``).
TEMP_SUFFIX = ".partial"
_FULL = (errno.ENOSPC, getattr(errno, "EDQUOT", errno.ENOSPC), errno.EFBIG)
_MAX_NAME = 200


class ReadError(OvercookedPOError):
    """A file that cannot be read: missing, not a regular file, too large, too deep, corrupt.

    ``path`` is the file (None when the text was not read from one) and ``reason`` the
    message without it, for callers that name the file their own way."""

    def __init__(self, message: str, path: str | os.PathLike[str] | None = None,
                 reason: str | None = None) -> None:
        super().__init__(message)
        self.path = None if path is None else os.fspath(path)
        self.reason = reason or message


def _refuse(what: str, path: str | os.PathLike[str], reason: str) -> ReadError:
    return ReadError(f"{what} {os.fspath(path)!r} {reason}", path, reason)


class WriteError(OutputError):
    """A file that cannot be written: outside its folder, in the way, or the disk failed."""


def os_error_reason(e: OSError) -> str:
    """An OSError's reason for a message: its text, and "(disk full)" where the disk or a
    quota is full."""
    text = e.strerror or str(e)
    if e.errno in _FULL:
        text += " (disk full)"
    return text


# -- names and paths ---------------------------------------------------------------------------
def safe_name(name: Any, what: str = "name") -> str:
    """``name`` if it can be one file name inside a folder; else :class:`WriteError`.

    A safe name is a non-empty string of at most 200 bytes, with no path separator, no NUL or
    control character, not ``.`` or ``..`` and not starting with ``.`` (hidden and temporary
    files are the package's own) or ``-``. ``what`` says where the name came from.
    """
    if not isinstance(name, str):
        raise WriteError(f"{what} {name!r} is a {type(name).__name__}, not a text name")
    bad = None
    if not name:
        bad = "is empty"
    elif "/" in name or "\\" in name or (os.altsep and os.altsep in name):
        bad = "holds a path separator"
    elif any(ord(c) < 32 or ord(c) == 127 for c in name):
        bad = "holds a control character"
    elif name.startswith((".", "-")):
        bad = "starts with '.' or '-'"
    elif len(name.encode("utf-8", "surrogatepass")) > _MAX_NAME:
        bad = f"is longer than {_MAX_NAME} bytes"
    if bad:
        raise WriteError(f"{what} {name!r} cannot be a file name: it {bad}; use letters, "
                         "digits, '_', '-' and '.' (not first)")
    return name


def confined(folder: str | os.PathLike[str], relative: str) -> Path:
    """``folder/relative`` after checking that it stays inside ``folder``: ``relative`` is
    '/'-separated, each part a :func:`safe_name`, and no existing folder on the way is a link
    leading out of ``folder``. Raises :class:`WriteError` naming the path."""
    if not isinstance(relative, str):
        raise WriteError(f"output name {relative!r} is not text")
    parts = relative.split("/")
    for part in parts:
        safe_name(part, f"part {part!r} of the output name {relative!r}:")
    base = Path(folder)
    path = base.joinpath(*parts)
    root = os.path.realpath(base)
    parent = os.path.realpath(path.parent)
    if os.path.commonpath([root, parent]) != root:
        raise WriteError(f"{str(path)!r} would be written outside the output folder "
                         f"{str(base)!r} (a link leads out of it)")
    return path


def _make_folder(folder: Path) -> Path:
    try:
        if folder.exists() and not folder.is_dir():
            raise WriteError(f"output folder {str(folder)!r} is a file, not a folder; choose "
                             "a folder (it is created if missing)")
        folder.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        raise WriteError(f"cannot create the output folder {str(folder)!r}: {os_error_reason(e)}") \
            from None
    return folder


# -- writing -----------------------------------------------------------------------------------
def sync_folder(folder: Path) -> None:
    """Make a rename or removal in ``folder`` durable (fsync the folder; a no-op where the
    system cannot)."""
    try:
        fd = os.open(folder, os.O_RDONLY | getattr(os, "O_DIRECTORY", 0))
    except OSError:
        return  # not supported (Windows): the rename is still atomic
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)


def temp_file_beside(path: str | os.PathLike[str]) -> tuple[int, Path]:
    """A new temporary file beside ``path`` (``.<name>.<random>.partial``), open for writing:
    its descriptor and path. It has the permissions the final file is to have: those of the
    regular file it replaces, else a new file's (0o666 less the process's umask, as ``open``
    gives; not ``mkstemp``'s owner-only 0o600). Raises ``OSError``."""
    path = Path(path)
    flags = (os.O_WRONLY | os.O_CREAT | os.O_EXCL | getattr(os, "O_CLOEXEC", 0)
             | getattr(os, "O_BINARY", 0))
    for _ in range(100):
        tmp = path.parent / f".{path.name}.{secrets.token_hex(6)}{TEMP_SUFFIX}"
        try:
            fd = os.open(tmp, flags, 0o666)
            break
        except FileExistsError:
            continue
    else:
        raise OSError(errno.EEXIST, "no free temporary name", str(path.parent))
    try:
        old = os.stat(path)
        if stat.S_ISREG(old.st_mode):
            os.chmod(tmp, stat.S_IMODE(old.st_mode))
    except FileNotFoundError:
        pass
    except OSError:
        os.close(fd)
        tmp.unlink(missing_ok=True)
        raise
    return fd, tmp


def _temp_for(path: Path) -> tuple[int, Path]:
    try:
        return temp_file_beside(path)
    except OSError as e:
        raise WriteError(f"cannot write {str(path)!r}: {os_error_reason(e)}") from None


@contextmanager
def _temp_file(path: Path, mode: str, compress: bool) -> Iterator[tuple[IO[Any], Path]]:
    """A file object on a new temporary file beside ``path``, flushed and fsynced when the
    block ends; the temporary file is removed if the block or the flush fails."""
    if mode not in ("w", "wb"):
        raise ValueError(f"mode {mode!r}: use 'w' (UTF-8 text) or 'wb' (bytes)")
    fd, tmp = _temp_for(path)
    try:
        with open(fd, "wb") as raw:
            sink: IO[Any] = raw
            packer = None
            if compress:
                packer = _gzip.GzipFile(filename="", fileobj=raw, mode="wb", mtime=0)
                sink = packer
            text = io.TextIOWrapper(sink, encoding="utf-8", newline="") if mode == "w" else None
            yield (text if text is not None else sink), tmp
            if text is not None:
                text.flush()
                text.detach()
            if packer is not None:
                packer.close()
            raw.flush()
            os.fsync(raw.fileno())
    except OSError as e:
        tmp.unlink(missing_ok=True)
        raise WriteError(f"cannot write {str(path)!r}: {os_error_reason(e)}") from None
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise


@contextmanager
def atomic_write(path: str | os.PathLike[str], mode: str = "wb", *,
                 compress: bool = False) -> Iterator[IO[Any]]:
    """A file object (``mode`` "w": UTF-8 text written as is; "wb": bytes; ``compress``:
    gzip) whose content replaces ``path`` when the block ends without error; otherwise
    ``path`` is left as it was and the temporary file is removed. Raises :class:`WriteError`
    naming the file when the disk fails. The caller confines ``path`` (see :func:`confined`).
    """
    path = Path(path)
    with _temp_file(path, mode, compress) as (f, tmp):
        yield f
    try:
        os.replace(tmp, path)
    except OSError as e:
        tmp.unlink(missing_ok=True)
        raise WriteError(f"cannot write {str(path)!r}: {os_error_reason(e)}") from None
    sync_folder(path.parent)


def write_bytes(path: str | os.PathLike[str], data: bytes) -> Path:
    """Replace ``path`` with ``data`` atomically (see :func:`atomic_write`); its path."""
    with atomic_write(path, "wb") as f:
        f.write(data)
    return Path(path)


def write_text(path: str | os.PathLike[str], text: str) -> Path:
    """Replace ``path`` with ``text`` (UTF-8) atomically (see :func:`atomic_write`)."""
    return write_bytes(path, text.encode("utf-8"))


def write_figure(figure: Any, path: str | os.PathLike[str], **savefig: Any) -> Path:
    """Save a matplotlib figure to ``path`` atomically: drawn to memory with
    ``figure.savefig(buffer, **savefig)`` (the format from the path's suffix unless given),
    then written as :func:`write_bytes` does; its path."""
    buffer = io.BytesIO()
    savefig.setdefault("format", Path(path).suffix.lstrip(".") or "png")
    figure.savefig(buffer, **savefig)
    return write_bytes(path, buffer.getvalue())


class OutputFolder:
    """An output folder (created if missing) that knows which of its files the package wrote.

    Every write goes through :meth:`path` (confined under the folder) and :func:`atomic_write`
    and is recorded in the folder's :data:`MANIFEST`. A file that exists and is not in the
    manifest is never replaced or removed.
    """

    def __init__(self, folder: str | os.PathLike[str]) -> None:
        self.folder = _make_folder(Path(folder))
        self._manifest = self.folder / MANIFEST

    def path(self, relative: str) -> Path:
        """The confined path of ``relative`` (see :func:`confined`)."""
        return confined(self.folder, relative)

    def written(self) -> set[str]:
        """The files (relative, '/'-separated) the package wrote here, by its manifest."""
        if not os.path.lexists(self._manifest):
            return set()
        doc = read_json(self._manifest, "the output manifest", max_bytes=64 << 20)
        files = doc.get("files") if isinstance(doc, dict) else None
        if not isinstance(files, list) or not all(isinstance(f, str) for f in files):
            raise ReadError(f"the output manifest {str(self._manifest)!r} is not a list of "
                            "file names; remove it only if you know which files are the "
                            "package's")
        return set(files)

    def _record(self, files: Iterable[str]) -> None:
        body = json.dumps({"files": sorted(set(files))}, indent=1) + "\n"
        write_text(self._manifest, body)

    def check_free(self, relative: str, overwrite: bool) -> Path:
        """The confined path of ``relative`` if it may be written: free, or (with
        ``overwrite``) written by the package before. Raises :class:`WriteError` otherwise."""
        path = self.path(relative)
        if os.path.lexists(path):
            if not overwrite:
                raise WriteError(f"{str(path)!r} exists; pass --overwrite to replace it, or "
                                 "choose another output folder")
            if relative not in self.written() or not path.is_file() or path.is_symlink():
                raise WriteError(f"{str(path)!r} exists and was not written by overcooked_po; "
                                 "it is left alone: remove it yourself or choose another "
                                 "output folder")
        return path

    @contextmanager
    def open(self, relative: str, mode: str = "wb", *, overwrite: bool = False,
             compress: bool = False) -> Iterator[IO[Any]]:
        """Write one file atomically (see :func:`atomic_write`) and record it."""
        path = self.check_free(relative, overwrite)
        _make_folder(path.parent)
        self._record(self.written() | {relative})  # before: a crash leaves it claimed
        with atomic_write(path, mode, compress=compress) as f:
            yield f

    def write(self, relative: str, data: str | bytes, *, overwrite: bool = False) -> Path:
        """Write ``data`` (text as UTF-8) to ``relative`` atomically; its path."""
        with self.open(relative, "wb", overwrite=overwrite) as f:
            f.write(data.encode("utf-8") if isinstance(data, str) else data)
        return self.path(relative)

    @contextmanager
    def batch(self, *, overwrite: bool = False, prune: str | None = None,
              allow_empty: bool = False) -> Iterator[Batch]:
        """Stage several files and put them in place together when the block ends.

        Nothing under its final name changes until every staged file is complete. Then the
        staged files replace their targets and, with ``overwrite`` and a glob ``prune``, the
        package's earlier files matching ``prune`` that were not rewritten are removed. An
        error (or a batch with nothing staged, unless ``allow_empty``) leaves the folder as
        it was. Targets are checked with :meth:`check_free` when staged.
        """
        staged = Batch(self, overwrite)
        try:
            yield staged
            if not staged.files and not allow_empty:
                raise WriteError(f"nothing to write in {str(self.folder)!r}; its files are "
                                 "left as they were")
            staged._commit(prune if overwrite else None)
        finally:
            staged._discard()


class Batch:
    """Files staged by :meth:`OutputFolder.batch` (use :meth:`open`)."""

    def __init__(self, out: OutputFolder, overwrite: bool) -> None:
        self.out = out
        self.overwrite = overwrite
        self.files: dict[str, Path] = {}

    @contextmanager
    def open(self, relative: str, mode: str = "wb", *,
             compress: bool = False) -> Iterator[IO[Any]]:
        """Stage ``relative``: a file object whose content is kept when the block ends."""
        if relative in self.files:
            raise WriteError(f"{str(self.out.path(relative))!r} is written twice in one "
                             "output; two sources map to the same name")
        path = self.out.check_free(relative, self.overwrite)
        _make_folder(path.parent)
        with _temp_file(path, mode, compress) as (f, tmp):
            self.files[relative] = tmp
            yield f

    def write(self, relative: str, data: str | bytes) -> None:
        """Stage ``data`` (text as UTF-8) as ``relative``."""
        with self.open(relative, "wb") as f:
            f.write(data.encode("utf-8") if isinstance(data, str) else data)

    def _commit(self, prune: str | None) -> None:
        out = self.out
        for relative in self.files:  # checked again: the folder may have changed meanwhile
            out.check_free(relative, self.overwrite)
        old = out.written()
        new = set(self.files)
        out._record(old | new)  # claimed first: a crash midway leaves them the package's
        for relative, tmp in list(self.files.items()):
            target = out.path(relative)
            try:
                os.replace(tmp, target)
            except OSError as e:
                raise WriteError(f"cannot write {str(target)!r}: {os_error_reason(e)}") from None
            del self.files[relative]
            sync_folder(target.parent)
        kept = old | new
        if prune is not None:
            for relative in sorted(old - new):
                if fnmatch(relative, prune):
                    path = out.path(relative)
                    if path.is_file() and not path.is_symlink():
                        path.unlink(missing_ok=True)
                    kept.discard(relative)
        out._record(kept)

    def _discard(self) -> None:
        for tmp in self.files.values():
            tmp.unlink(missing_ok=True)
        self.files.clear()


# -- reading -----------------------------------------------------------------------------------
def _kind(mode: int) -> str:
    if stat.S_ISDIR(mode):
        return "a folder"
    if stat.S_ISFIFO(mode):
        return "a FIFO (named pipe)"
    if stat.S_ISSOCK(mode):
        return "a socket"
    if stat.S_ISCHR(mode) or stat.S_ISBLK(mode):
        return "a device"
    return "not a regular file"


def _stat_problem(path: Path) -> str | None:
    """Why ``path`` is not a readable regular file (None if it is one)."""
    try:
        st = os.stat(path)
    except FileNotFoundError:
        return "is a link to a missing file" if os.path.islink(path) else "does not exist"
    except OSError as e:
        if e.errno == errno.ELOOP:
            return "is a loop of links"
        return f"cannot be read: {os_error_reason(e)}"
    if not stat.S_ISREG(st.st_mode):
        return f"is {_kind(st.st_mode)}, not a regular file"
    return None


def check_regular(path: str | os.PathLike[str], what: str = "file") -> Path:
    """``path`` if it is (a link to) a regular file; else :class:`ReadError` saying what it
    is (missing, a dangling link, a loop of links, a FIFO, a device, a socket, a folder)."""
    problem = _stat_problem(Path(path))
    if problem:
        raise _refuse(what, path, problem)
    return Path(path)


def regular_files(paths: Iterable[Path], what: str = "file") -> tuple[list[Path], list[str]]:
    """The regular files among ``paths`` and a message for each other one (special files,
    dangling links, link loops), so that a folder scan reports what it passes over."""
    good, problems = [], []
    for path in paths:
        problem = _stat_problem(Path(path))
        if problem:
            problems.append(f"{what} {os.fspath(path)!r} {problem}")
        else:
            good.append(Path(path))
    return good, problems


def open_regular(path: str | os.PathLike[str], what: str = "file",
                 max_bytes: int = MAX_BYTES) -> IO[bytes]:
    """A binary file object on ``path`` if it is a regular file of at most ``max_bytes``.

    The file is checked before it is opened and again once open (opened without blocking, so
    a FIFO put in its place cannot hang the reader). Raises :class:`ReadError` naming it.
    """
    path = check_regular(path, what)
    flags = os.O_RDONLY | getattr(os, "O_NONBLOCK", 0) | getattr(os, "O_CLOEXEC", 0) \
        | getattr(os, "O_BINARY", 0)
    try:
        fd = os.open(path, flags)
    except OSError as e:
        raise _refuse(what, path, _stat_problem(path) or
                      f"cannot be read: {os_error_reason(e)}") from None
    try:
        st = os.fstat(fd)
        if not stat.S_ISREG(st.st_mode):
            raise _refuse(what, path, f"is {_kind(st.st_mode)}, not a regular file")
        if st.st_size > max_bytes:
            raise _refuse(what, path, f"is {st.st_size} bytes, more than the {max_bytes} "
                          "this reader accepts")
        if hasattr(os, "set_blocking"):
            os.set_blocking(fd, True)
    except BaseException:
        os.close(fd)
        raise
    return open(fd, "rb")


def read_bytes(path: str | os.PathLike[str], what: str = "file",
               max_bytes: int = MAX_BYTES) -> bytes:
    """The bytes of a regular file of at most ``max_bytes`` (see :func:`open_regular`)."""
    with open_regular(path, what, max_bytes) as f:
        try:
            data = f.read(max_bytes + 1)
        except OSError as e:
            raise _refuse(what, path, f"cannot be read: {os_error_reason(e)}") from None
    if len(data) > max_bytes:
        raise _refuse(what, path, f"is more than the {max_bytes} bytes this reader accepts")
    return data


def gunzip(data: bytes, where: str, max_bytes: int = MAX_BYTES) -> bytes:
    """``data`` decompressed from gzip, refused once it passes ``max_bytes`` (before more is
    inflated). Raises :class:`ReadError` naming ``where``."""
    import zlib

    inflate = zlib.decompressobj(wbits=31)
    try:
        out = inflate.decompress(data, max_bytes + 1)
    except zlib.error as e:
        raise ReadError(f"{where}: corrupt gzip stream: {e}") from None
    if len(out) > max_bytes:
        raise ReadError(f"{where}: more than {max_bytes} bytes once decompressed")
    if not inflate.eof:
        raise ReadError(f"{where}: the gzip stream is cut off (truncated file)")
    return out


def read_text(path: str | os.PathLike[str], what: str = "file",
              max_bytes: int = MAX_BYTES) -> str:
    """The UTF-8 text of a regular file of at most ``max_bytes`` (a gzip file is inflated,
    within the same limit)."""
    data = read_bytes(path, what, max_bytes)
    if data[:2] == b"\x1f\x8b":
        data = gunzip(data, f"{what} {str(path)!r}", max_bytes)
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as e:
        raise ReadError(f"{what} {str(path)!r} is not UTF-8 text (byte {e.start})") from None


def check_depth(value: Any, where: str, max_depth: int = MAX_DEPTH) -> Any:
    """``value`` if its lists, tuples and dicts nest at most ``max_depth`` deep; else
    :class:`ReadError` naming ``where``. Iterative: any depth is checked without recursing."""
    stack = [(value, 1)]
    while stack:
        item, depth = stack.pop()
        if isinstance(item, (dict, list, tuple)):
            if depth > max_depth:
                raise ReadError(f"{where} nests lists or tables more than {max_depth} deep")
            children = item.values() if isinstance(item, dict) else item
            stack.extend((child, depth + 1) for child in children)
    return value


def _refuse_constant(name: str) -> Any:
    raise ValueError(f"{name} is not a number JSON allows here")


def _finite_float(text: str) -> float:
    value = float(text)
    if not math.isfinite(value):
        raise ValueError(f"{text} is out of the range of a finite number")
    return value


def parse_json(text: str | bytes, where: str, max_depth: int = MAX_DEPTH,
               allow_nan: bool = False) -> Any:
    """The value of JSON ``text``, nesting at most ``max_depth`` deep and (unless
    ``allow_nan``) holding only finite numbers. Raises :class:`ReadError` naming ``where``
    and the line."""
    hooks: dict[str, Any] = {} if allow_nan else {"parse_constant": _refuse_constant,
                                                  "parse_float": _finite_float}
    try:
        value = json.loads(text, **hooks)
    except RecursionError:
        raise ReadError(f"{where} nests lists or objects more than {max_depth} deep") from None
    except json.JSONDecodeError as e:
        raise ReadError(f"{where}: not JSON: {e.msg} (line {e.lineno}, column {e.colno})") \
            from None
    except (ValueError, UnicodeDecodeError) as e:
        raise ReadError(f"{where}: {e}") from None
    return check_depth(value, where, max_depth)


def read_json(path: str | os.PathLike[str], what: str = "file", *,
              max_bytes: int = MAX_BYTES, max_depth: int = MAX_DEPTH,
              allow_nan: bool = False) -> Any:
    """The JSON value of a regular file (see :func:`read_text` and :func:`parse_json`)."""
    return parse_json(read_text(path, what, max_bytes), f"{what} {str(path)!r}", max_depth,
                      allow_nan)


def parse_toml(text: str, where: str, max_depth: int = MAX_DEPTH) -> dict[str, Any]:
    """The tables of TOML ``text``, nesting at most ``max_depth`` deep. Raises
    :class:`ReadError` naming ``where``."""
    try:
        value = tomllib.loads(text)
    except RecursionError:
        raise ReadError(f"{where} nests arrays or tables more than {max_depth} deep") from None
    except tomllib.TOMLDecodeError as e:
        raise ReadError(f"{where}: not TOML: {e}") from None
    return check_depth(value, where, max_depth)


def read_toml(path: str | os.PathLike[str], what: str = "file", *,
              max_bytes: int = 16 << 20, max_depth: int = MAX_DEPTH) -> dict[str, Any]:
    """The TOML tables of a regular file (see :func:`read_text` and :func:`parse_toml`)."""
    return parse_toml(read_text(path, what, max_bytes), f"{what} {str(path)!r}", max_depth)


# -- arrays ------------------------------------------------------------------------------------
def check_array_memory(shape: Any, dtype: Any, where: str,
                       limit: int = MAX_ARRAY_BYTES) -> int:
    """The bytes an array of ``shape`` and ``dtype`` takes, computed before it exists;
    :class:`ReadError` naming ``where`` when the shape is not a tuple of non-negative whole
    numbers, the dtype holds Python objects of unknown size, or it needs more than ``limit``."""
    if isinstance(shape, (int, np.integer)):
        shape = (shape,)
    if not isinstance(shape, (tuple, list)) or not all(
            isinstance(n, (int, np.integer)) and not isinstance(n, bool) and n >= 0
            for n in shape) or len(shape) > 64:
        raise ReadError(f"{where}: array shape {shape!r} is not a tuple of non-negative whole "
                        "numbers")
    try:
        dt = np.dtype(dtype)
    except (TypeError, ValueError) as e:
        raise ReadError(f"{where}: array dtype {dtype!r} is not a numpy dtype: {e}") from None
    count = math.prod(int(n) for n in shape)
    size = count * max(dt.itemsize, 8 if dt.hasobject else 1)
    if size > limit:
        raise ReadError(f"{where}: an array of shape {tuple(int(n) for n in shape)} and dtype "
                        f"{dt} needs {size} bytes, more than the {limit} this reader allocates")
    return size


def load_npz(path: str | os.PathLike[str], what: str = "arrays", *,
             max_bytes: int = MAX_BYTES, max_array_bytes: int = MAX_ARRAY_BYTES,
             names: Iterable[str] | None = None) -> dict[str, np.ndarray]:
    """The arrays of an ``.npz`` file, by name, without pickles.

    Each member's declared size and its ``.npy`` header (shape, dtype) are checked against
    ``max_array_bytes`` (for all members together) before a byte is inflated, so a small
    compressed file that would inflate to gigabytes is refused. ``names``, if given, are
    the members to read (others are ignored). Raises :class:`ReadError` naming the file.
    """
    where = f"{what} {str(path)!r}"
    wanted = None if names is None else set(names)
    out: dict[str, np.ndarray] = {}
    total = 0
    with open_regular(path, what, max_bytes) as f:
        try:
            archive = zipfile.ZipFile(f)
        except (zipfile.BadZipFile, OSError, ValueError) as e:
            raise ReadError(f"{where} cannot be read: not an .npz archive: {e}") from None
        with archive:
            for info in archive.infolist():
                key = info.filename[:-4] if info.filename.endswith(".npy") else info.filename
                if wanted is not None and key not in wanted:
                    continue
                if not info.filename.endswith(".npy"):
                    raise ReadError(f"{where}: member {info.filename!r} is not an .npy array")
                total += info.file_size
                if total > max_array_bytes:
                    raise ReadError(f"{where}: its arrays inflate to more than the "
                                    f"{max_array_bytes} bytes this reader allocates "
                                    f"({info.filename!r} alone declares {info.file_size})")
                out[key] = _read_member(archive, info, f"{where}, array {key!r}",
                                        max_array_bytes)
    if wanted is not None and wanted - set(out):
        raise ReadError(f"{where} lacks the arrays {sorted(wanted - set(out))}")
    return out


def _read_member(archive: zipfile.ZipFile, info: zipfile.ZipInfo, where: str,
                 limit: int) -> np.ndarray:
    fmt = np.lib.format
    try:
        with archive.open(info) as member:
            version = fmt.read_magic(member)
            if version == (1, 0):
                shape, fortran, dtype = fmt.read_array_header_1_0(member)
            elif version in ((2, 0), (3, 0)):
                shape, fortran, dtype = fmt.read_array_header_2_0(member)
            else:
                raise ReadError(f"{where}: unknown .npy version {version}")
            if dtype.hasobject:
                raise ReadError(f"{where}: holds Python objects (dtype {dtype}), which would "
                                "be unpickled; only plain numeric arrays are read")
            size = check_array_memory(shape, dtype, where, limit)
            data = member.read(size + 1)
    except ReadError:
        raise
    except (ValueError, OSError, EOFError, zipfile.BadZipFile, NotImplementedError) as e:
        raise ReadError(f"{where} cannot be read: corrupt: {e}") from None
    if len(data) != size:
        raise ReadError(f"{where}: holds {len(data)} bytes of data for a declared {size}")
    array = np.frombuffer(data, dtype=dtype)
    return array.reshape(shape[::-1]).T.copy() if fortran else array.reshape(shape).copy()

