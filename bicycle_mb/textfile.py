"""Reading an input text file safely: UTF-8 only, regular files only, bounded size.

Every file the package reads as text (bicycle parameter files, scenario files) goes through
:func:`read_text`.  It refuses, with a message naming the file and saying what is wrong:

* a path with a NUL character in it (no file can have that name);
* a path that does not exist, or cannot be opened (permission, a broken symlink);
* anything that is not a regular file: a folder, a FIFO (reading one would wait for a writer
  forever), a device such as ``/dev/zero`` (endless) or a socket, also through a symlink;
* a file larger than ``max_bytes`` (:data:`MAX_BYTES`, 1 MiB by default: the shipped
  parameter and scenario files are about 1 kB);
* bytes that are not UTF-8: the first undecodable byte is named with its line and column.  A
  UTF-16 or UTF-32 file (as some Windows editors write) is recognized by its byte-order mark
  and named as such;
* a NUL character in the text (binary data, or UTF-16 written without a byte-order mark).

A UTF-8 byte-order mark at the start is allowed and removed.

Every TOML text (model, scenario, study and control files) is parsed by :func:`parse_toml`: invalid
TOML and TOML nested so deeply that the parser would exhaust Python's recursion (``a = [[[[...]]]]``
thousands deep) are both refused as "not valid TOML", with the file named.

The exception raised is chosen by the caller (``error``), so that a parameter file's reader
raises :class:`~bicycle_mb.errors.ParameterError` and a scenario file's reader
:class:`~bicycle_mb.errors.ScenarioError`.
"""

from __future__ import annotations

import codecs
import os
import stat

from .errors import BicycleError, ParameterError

__all__ = ["MAX_BYTES", "read_text", "parse_toml"]

#: Largest input file accepted (bytes).  The package's inputs are hand-written files of a few
#: dozen lines; 1 MiB is a thousand times the largest of them and small enough to read at once.
MAX_BYTES = 1 << 20

_UTF8_BOM = codecs.BOM_UTF8
#: Byte-order marks of encodings that are not UTF-8, longest first (UTF-32-LE starts like UTF-16-LE).
_OTHER_BOMS = ((codecs.BOM_UTF32_LE, "UTF-32 (little-endian)"), (codecs.BOM_UTF32_BE, "UTF-32 (big-endian)"),
               (codecs.BOM_UTF16_LE, "UTF-16 (little-endian)"), (codecs.BOM_UTF16_BE, "UTF-16 (big-endian)"))

_KINDS = ((stat.S_ISDIR, "a folder"), (stat.S_ISFIFO, "a FIFO (named pipe)"), (stat.S_ISCHR, "a character device"),
          (stat.S_ISBLK, "a block device"), (stat.S_ISSOCK, "a socket"))


def _fail(error: type[BicycleError], name: str, message: str) -> BicycleError:
    if issubclass(error, ParameterError):
        return error(message, source=name)
    return error(f"{name}: {message}")


def _kind(mode: int) -> str:
    for test, kind in _KINDS:
        if test(mode):
            return kind
    return "not a regular file"


def _where(data: bytes, offset: int) -> str:
    line = data.count(b"\n", 0, offset) + 1
    column = offset - (data.rfind(b"\n", 0, offset) + 1) + 1
    return f"line {line}, column {column}"


def read_text(path: str | os.PathLike, *, error: type[BicycleError] = ParameterError, what: str = "file",
              max_bytes: int = MAX_BYTES) -> str:
    """The text of a UTF-8 file (a leading byte-order mark removed), checked as described above.

    Parameters
    ----------
    path : str or path-like
        The file to read.
    error : type
        The exception class to raise, a subclass of :class:`~bicycle_mb.errors.BicycleError`.
        :class:`~bicycle_mb.errors.ParameterError` and its subclasses are raised as
        ``error(message, source=path)``; any other class as ``error(f"{path}: {message}")``.
        Either way the message starts with the path.
    what : str
        What the file is, for the messages ("model file", "scenario file").
    max_bytes : int
        Largest size accepted, in bytes.

    Returns
    -------
    str
        The decoded text, line endings as in the file.

    Raises
    ------
    error
        For each of the refusals listed in the module docstring.
    """
    name = os.fspath(path)
    if isinstance(name, bytes):
        name = os.fsdecode(name)
    if "\x00" in name:
        raise _fail(error, repr(name), f"the {what} path contains a NUL character")
    # stat before open: opening a FIFO would wait for a writer, and opening some devices acts on them.
    try:
        info = os.stat(name)
    except FileNotFoundError:
        raise _fail(error, name, f"{what} not found") from None
    except OSError as exc:
        raise _fail(error, name, f"cannot read the {what}: {exc.strerror or exc}") from None
    if not stat.S_ISREG(info.st_mode):
        raise _fail(error, name, f"the {what} is {_kind(info.st_mode)}, not a regular file") from None
    try:
        fd = os.open(name, os.O_RDONLY | getattr(os, "O_NONBLOCK", 0) | getattr(os, "O_CLOEXEC", 0))
    except OSError as exc:
        raise _fail(error, name, f"cannot read the {what}: {exc.strerror or exc}") from None
    try:
        info = os.fstat(fd)  # the file opened, which a rename since the stat above may have changed
        if not stat.S_ISREG(info.st_mode):
            raise _fail(error, name, f"the {what} is {_kind(info.st_mode)}, not a regular file")
        if info.st_size > max_bytes:
            raise _fail(error, name, f"the {what} is {info.st_size} bytes long, more than the {max_bytes} "
                                     f"bytes an input file may have")
        chunks, size = [], 0
        while size <= max_bytes:
            chunk = os.read(fd, max_bytes + 1 - size)
            if not chunk:
                break
            chunks.append(chunk)
            size += len(chunk)
    except OSError as exc:
        raise _fail(error, name, f"cannot read the {what}: {exc.strerror or exc}") from None
    finally:
        os.close(fd)
    data = b"".join(chunks)
    if len(data) > max_bytes:
        raise _fail(error, name, f"the {what} is more than the {max_bytes} bytes an input file may have")
    return _decode(data, name, error, what)


def _decode(data: bytes, name: str, error: type[BicycleError], what: str) -> str:
    for bom, encoding in _OTHER_BOMS:
        if data.startswith(bom):
            raise _fail(error, name, f"the {what} is encoded as {encoding}, not UTF-8 (it starts with that "
                                     f"encoding's byte-order mark); save it as UTF-8")
    if data.startswith(_UTF8_BOM):
        data = data[len(_UTF8_BOM):]
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise _fail(error, name, f"the {what} is not UTF-8 text: byte 0x{data[exc.start]:02x} at "
                                 f"{_where(data, exc.start)} is not valid UTF-8 ({exc.reason}); save it as "
                                 f"UTF-8") from None
    nul = data.find(b"\x00")  # in UTF-8 a zero byte is always the character U+0000
    if nul >= 0:
        raise _fail(error, name, f"the {what} contains a NUL character at {_where(data, nul)}: it is binary "
                                 f"data or UTF-16 without a byte-order mark, not UTF-8 text")
    return text


def parse_toml(text: str, source, *, error: type[BicycleError] = ParameterError) -> dict:
    """``text`` parsed as TOML; invalid or too deeply nested TOML raises ``error`` naming ``source``
    (as :func:`read_text` raises it)."""
    import tomllib

    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        problem = f"not valid TOML: {exc}"
    except RecursionError:
        problem = "not valid TOML: nested too deeply"
    raise _fail(error, str(source), problem)
