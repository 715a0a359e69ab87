"""Safe file handling shared by every rlwpr file format: atomic writes, bounded reads.

Writing (:func:`atomic_write`, :func:`save_figure`): the destination is checked
first (:func:`destination`: a symlink is followed, an existing FIFO, device,
folder or read-only file refused); the content goes to a temporary file in the
destination's folder (``.NAME.PID.RANDOM.tmp``, NAME shortened to 48 characters
and a hash when longer than 96 bytes), is
flushed and ``fsync``-ed, then renamed over the destination with
``os.replace`` (atomic on POSIX and Windows). A reader therefore sees the old
file or the new one, never a mix; concurrent writers leave one complete file
(the last rename wins). The temporary file is removed on every exit path that
runs Python code (exceptions, ``KeyboardInterrupt``); one left by a killed
process (``kill -9``) is removed by the next write to the same destination
once its process is gone.

Reading (:class:`NpzReader`): an ``.npz`` archive (a zip of ``.npy`` arrays) is
read member by member with every size known before anything is decompressed:

* only regular files are opened (a FIFO or device would block or stream for
  ever), without blocking on open;
* the zip directory is checked against the file size; only stored or deflated
  members are accepted (no encryption, no bzip2/lzma: their expansion ratio is
  unbounded), and a deflated member may not declare more than
  ``MAX_RATIO`` times its compressed size;
* the declared sizes of all members together may not exceed the read budget,
  ``BUDGET_BASE + BUDGET_RATIO × file size`` unless the caller gives one;
* each array's ``.npy`` header (shape, dtype) is parsed first and checked by the
  caller (:meth:`NpzReader.info`), then exactly that many bytes are read;
  object arrays (pickles) are refused;
* every failure is a ``ValueError`` naming the file and the problem — never
  ``zlib.error``, ``MemoryError``, ``RecursionError`` or a zipfile exception.
"""

from __future__ import annotations

import contextlib
import errno
import hashlib
import json
import math
import numbers
import os
import re
import stat
import tempfile
import threading
import zipfile
from collections.abc import Callable, Iterable, Iterator
from typing import IO, Any

import numpy as np

#: Deflate cannot expand more than ~1032:1; a member declaring more is corrupt or crafted.
MAX_RATIO = 1100
#: Read budget of a file of s bytes: BUDGET_BASE + BUDGET_RATIO * s bytes of decompressed data.
BUDGET_BASE = 64 << 20
BUDGET_RATIO = 256
_MAX_NPY_HEADER = 10_000

_umask_lock = threading.Lock()
_umask: int | None = None


def _file_mode() -> int:
    """Permissions of a new file as open() would give it (mkstemp uses 0600)."""
    global _umask
    with _umask_lock:
        if _umask is None:
            _umask = os.umask(0)
            os.umask(_umask)
    return 0o666 & ~_umask


def _pid_alive(pid: int) -> bool:
    if pid == os.getpid():
        return True
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except (PermissionError, OSError):
        return True
    return True


def _temp_stem(base: str) -> str:
    """The part of a destination's name its temporary files carry: the name itself, or
    for a long name its first characters and a hash (a temporary name must stay within
    the file system's 255 bytes however long the destination's name is)."""
    if len(base.encode("utf-8", "surrogateescape")) <= 96:
        return base
    digest = hashlib.sha1(base.encode("utf-8", "surrogateescape")).hexdigest()[:12]
    return base[:48].encode("utf-8", "surrogateescape")[:48].decode("utf-8", "ignore") \
        + "~" + digest


def _remove_stale(folder: str, base: str) -> None:
    """Remove temporary files of ``base`` left in ``folder`` by processes that are gone."""
    pat = re.compile(r"^\." + re.escape(_temp_stem(base)) + r"\.(\d+)\.[^.]+\.tmp$")
    try:
        names = os.listdir(folder)
    except OSError:
        return
    for name in names:
        m = pat.match(name)
        if m and not _pid_alive(int(m.group(1))):
            with contextlib.suppress(OSError):
                os.unlink(os.path.join(folder, name))


def _kind_of(mode: int) -> str:
    """What a file that is not a regular file is, for messages ("a FIFO", …)."""
    return ("a FIFO" if stat.S_ISFIFO(mode) else "a directory" if stat.S_ISDIR(mode) else
            "a device" if stat.S_ISCHR(mode) or stat.S_ISBLK(mode) else
            "a socket" if stat.S_ISSOCK(mode) else "not a regular file")


def _named(exc: OSError, path: str) -> OSError:
    """``exc`` as the same kind of OSError, naming the destination (not a temporary file)."""
    if exc.errno is None:
        return exc
    return OSError(exc.errno, f"cannot save {path!r}: {exc.strerror}")


def destination(path: str | os.PathLike[str]) -> str:
    """The file a save to ``path`` replaces, checked before anything is written.

    A symbolic link is followed: the file it points to is replaced and the link kept
    (as ``open(path, "w")`` would). Refused (``OSError`` naming the path): a folder, an
    existing file that is not a regular file (a FIFO, a device, a socket: replacing it
    would remove it), a read-only file, a folder that does not exist."""
    p = os.fspath(path)
    if not p:
        raise FileNotFoundError(errno.ENOENT, "cannot save to an empty path")
    if os.path.islink(p):
        p = os.path.realpath(p)
    try:
        st = os.stat(p)
    except FileNotFoundError:
        st = None
    except OSError as exc:
        raise _named(exc, p) from None
    if st is not None:
        if stat.S_ISDIR(st.st_mode):
            raise IsADirectoryError(errno.EISDIR, f"cannot save {p!r}: it is a folder, not a "
                                                  "file name")
        if not stat.S_ISREG(st.st_mode):
            raise OSError(errno.EEXIST, f"cannot save {p!r}: it exists and is "
                                        f"{_kind_of(st.st_mode)}, not a regular file (it "
                                        "would be replaced)")
        if not st.st_mode & 0o222 or not os.access(p, os.W_OK):
            raise PermissionError(errno.EACCES, f"cannot save {p!r}: the file is read-only")
    folder = os.path.dirname(os.path.abspath(p))
    if not os.path.isdir(folder):
        raise FileNotFoundError(errno.ENOENT, f"cannot save {p!r}: folder {folder!r} does "
                                              "not exist")
    return p


def atomic_write(path: str | os.PathLike[str], write: Callable[[IO[bytes]], Any]) -> None:
    """Create or replace ``path`` atomically with what ``write(fileobj)`` writes.

    ``write`` gets a binary file object (for text: ``f.write(s.encode())``).
    On any failure (including KeyboardInterrupt) the destination is unchanged
    and no temporary file is left. The destination is checked first
    (:func:`destination`: a symlink is followed; a FIFO, device, folder or
    read-only file is refused); an ``OSError`` (full disk, file size limit, …)
    names the destination, not the temporary file.
    """
    p = destination(path)
    folder = os.path.dirname(os.path.abspath(p))
    base = os.path.basename(p)
    _remove_stale(folder, base)
    try:
        fd, tmp = tempfile.mkstemp(prefix=f".{_temp_stem(base)}.{os.getpid()}.",
                                   suffix=".tmp", dir=folder)
    except OSError as exc:
        raise _named(exc, p) from None
    try:
        with os.fdopen(fd, "wb") as f:
            write(f)
            f.flush()
            os.fsync(f.fileno())
        os.chmod(tmp, _file_mode())
        os.replace(tmp, p)
    except BaseException as exc:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
        if isinstance(exc, OSError):
            raise _named(exc, p) from None
        raise
    with contextlib.suppress(OSError):  # make the rename itself durable (POSIX)
        dfd = os.open(folder, os.O_RDONLY)
        try:
            os.fsync(dfd)
        finally:
            os.close(dfd)


def write_text(path: str | os.PathLike[str], text: str) -> None:
    """:func:`atomic_write` of a UTF-8 text."""
    data = text.encode("utf-8")
    atomic_write(path, lambda f: f.write(data))


def save_figure(fig: Any, path: str | os.PathLike[str], **kwargs: Any) -> None:
    """``fig.savefig(path, **kwargs)``, atomically (format from the file name)."""
    ext = os.path.splitext(os.fspath(path))[1].lstrip(".").lower() or "png"
    kwargs.setdefault("format", ext)
    atomic_write(path, lambda f: fig.savefig(f, **kwargs))


# ============================================================================ reading
# what parsing a hostile archive can raise (zipfile, zlib, numpy's .npy header parser,
# which may use tokenize/ast: TokenError, SyntaxError, RecursionError, MemoryError, …):
# every Exception is turned into a ValueError naming the file and the entry
_READ_ERRORS = (Exception,)


def check_max_bytes(value: Any, name: str = "max_bytes") -> int:
    """A read budget given by a caller: a positive integer number of bytes (``TypeError``
    for anything else that is not a number, ``ValueError`` for a number that is not a
    positive integer: inf, NaN, -1, 0.5)."""
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise TypeError(f"{name} must be None or a positive integer number of bytes, got "
                        f"{value!r}")
    if not isinstance(value, numbers.Integral) and not (math.isfinite(value)
                                                        and value == int(value)):
        raise ValueError(f"{name} must be None or a positive integer number of bytes, got "
                         f"{value!r}")
    if int(value) < 1:
        raise ValueError(f"{name} must be a positive number of bytes, got {value!r}")
    return int(value)


def open_regular(path: str | os.PathLike[str],
                 error: Callable[[str], Exception]) -> tuple[IO[bytes], int]:
    """Open ``path`` for reading if it is a regular file: (binary file object, size).

    Opened without blocking (a FIFO would block the open for ever) and checked with
    ``fstat`` on the open file (no race with a rename); a FIFO, device, socket or folder
    is refused with ``error(message)``. A missing file is a ``FileNotFoundError``.
    (Pseudo-files such as ``/proc/self/mem`` are regular files that cannot be read:
    the reader's first read raises; callers turn that into ``error``.)"""
    fd = -1
    try:
        fd = os.open(os.fspath(path), os.O_RDONLY | getattr(os, "O_NONBLOCK", 0)
                     | getattr(os, "O_CLOEXEC", 0))
    except FileNotFoundError:
        raise
    except OSError as exc:
        raise error(f"cannot open: {exc.strerror or exc}") from None
    try:
        st = os.fstat(fd)
        if not stat.S_ISREG(st.st_mode):
            raise error(f"is {_kind_of(st.st_mode)}, not a regular file")
        if hasattr(os, "set_blocking"):
            os.set_blocking(fd, True)
        fh = os.fdopen(fd, "rb")
        fd = -1
        return fh, int(st.st_size)
    finally:
        if fd >= 0:
            os.close(fd)


def read_head(path: str | os.PathLike[str], error: Callable[[str], Exception],
              nbytes: int = 64) -> bytes:
    """The first ``nbytes`` of a regular file (see :func:`open_regular`); a file that
    cannot be read (EIO of ``/proc/self/mem``, …) is ``error``."""
    fh, _ = open_regular(path, error)
    with fh:
        try:
            return fh.read(nbytes)
        except OSError as exc:
            raise error(f"cannot read: {exc.strerror or exc} (not a readable regular "
                        "file)") from None


class NpzReader:
    """Bounded reading of one ``.npz`` archive (see the module docstring).

    ``with NpzReader(path, "rlwpr model file") as z:`` then ``z.names``,
    ``z.info(name)`` → (shape, dtype) from the array's header only, and
    ``z.read(name, dtype, shape)`` / ``z.read_text(name)``. ``budget``: most
    decompressed bytes allowed (default from the file size).
    """

    def __init__(self, path: str | os.PathLike[str], what: str = "file",
                 budget: int | None = None) -> None:
        self.path = os.fspath(path)
        self.what = what
        self._fh: IO[bytes] | None = None
        self._zf: zipfile.ZipFile | None = None
        limit = None if budget is None else check_max_bytes(budget)
        self._fh, self.size = open_regular(self.path, self.error)
        try:
            try:
                head = self._fh.read(4)
            except OSError as exc:
                raise self.error(f"cannot read: {exc.strerror or exc}") from None
            if head != b"PK\x03\x04":
                raise self.error("not an .npz (zip) archive" + (" (empty file)" if not head
                                                                 else ""))
            self._fh.seek(0)
            self._zf = zipfile.ZipFile(self._fh)
            self.budget = BUDGET_BASE + BUDGET_RATIO * self.size if limit is None else limit
            self._infos = self._check_directory(self._zf)
        except ValueError:
            self.close()
            raise
        except _READ_ERRORS as exc:
            self.close()
            raise self.error(f"corrupt archive: {type(exc).__name__}: {exc}") from None

    # ------------------------------------------------------------------ plumbing
    def error(self, msg: str) -> ValueError:
        return ValueError(f"{self.path!r}: not a readable {self.what}: {msg}")

    def close(self) -> None:
        if self._zf is not None:
            self._zf.close()
            self._zf = None
        if self._fh is not None:
            self._fh.close()
            self._fh = None

    def __enter__(self) -> NpzReader:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def _check_directory(self, zf: zipfile.ZipFile) -> dict[str, zipfile.ZipInfo]:
        infos: dict[str, zipfile.ZipInfo] = {}
        total = 0
        for info in zf.infolist():
            name = info.filename
            if not name.endswith(".npy"):
                raise self.error(f"unexpected member {name!r} (an .npz holds .npy arrays only)")
            key = name[:-4]
            if key in infos:
                raise self.error(f"member {name!r} appears twice")
            if info.flag_bits & 0x1:
                raise self.error(f"member {name!r} is encrypted")
            if info.compress_type not in (zipfile.ZIP_STORED, zipfile.ZIP_DEFLATED):
                raise self.error(f"member {name!r} uses compression method "
                                 f"{info.compress_type} (only stored or deflated are read)")
            if info.header_offset + info.compress_size > self.size:
                raise self.error(f"member {name!r} extends past the end of the file "
                                 "(truncated?)")
            if info.compress_type == zipfile.ZIP_STORED and info.file_size != info.compress_size:
                raise self.error(f"member {name!r}: stored size mismatch")
            if info.file_size > MAX_RATIO * info.compress_size + 4096:
                raise self.error(f"member {name!r} declares {info.file_size} bytes from "
                                 f"{info.compress_size} compressed (more than deflate can give)")
            total += info.file_size
            infos[key] = info
        if total > self.budget:
            raise self.error(f"its arrays declare {total} bytes, more than the {self.budget} "
                             f"allowed for a file of {self.size} bytes")
        return infos

    @property
    def names(self) -> set[str]:
        """The array names in the archive."""
        return set(self._infos)

    def _open_member(self, name: str) -> tuple[IO[bytes], tuple[int, ...], np.dtype, bool, int]:
        if name not in self._infos:
            raise self.error(f"no {name!r} entry")
        assert self._zf is not None
        info = self._infos[name]
        fp = self._zf.open(info)
        try:
            version = np.lib.format.read_magic(fp)
            if version == (1, 0):
                shape, fortran, dtype = np.lib.format.read_array_header_1_0(
                    fp, max_header_size=_MAX_NPY_HEADER)
            elif version in ((2, 0), (3, 0)):
                shape, fortran, dtype = np.lib.format.read_array_header_2_0(
                    fp, max_header_size=_MAX_NPY_HEADER)
            else:
                raise ValueError(f"unsupported .npy version {version}")
            hlen = fp.tell() if fp.seekable() else -1
        except BaseException:
            fp.close()
            raise
        return fp, tuple(int(d) for d in shape), np.dtype(dtype), bool(fortran), hlen

    @contextlib.contextmanager
    def _entry_errors(self, name: str) -> Iterator[None]:
        """Every failure while reading entry ``name`` as one ValueError naming the file
        and the entry (a message that already names the file passes unchanged)."""
        try:
            yield
        except ValueError as exc:
            if str(exc).startswith(repr(self.path)):
                raise
            raise self.error(f"entry {name!r}: {exc}") from None
        except _READ_ERRORS as exc:
            raise self.error(f"entry {name!r} is corrupt: {type(exc).__name__}: {exc}") \
                from None

    def info(self, name: str) -> tuple[tuple[int, ...], np.dtype]:
        """Shape and dtype of array ``name``, from its header only."""
        with self._entry_errors(name):
            fp, shape, dtype, _, _ = self._open_member(name)
            fp.close()
        return shape, dtype

    def read(self, name: str, dtype: Any = None, shape: tuple[int | None, ...] | None = None
             ) -> np.ndarray:
        """Array ``name``, checked against ``dtype`` and ``shape`` (None: any size
        along that axis) before its data are decompressed."""
        with self._entry_errors(name):
            fp, shp, dt, fortran, hlen = self._open_member(name)
            try:
                if dt.hasobject or dt.kind not in "biufU":
                    raise self.error(f"entry {name!r} has dtype {dt} (numbers or text only)")
                if dtype is not None and dt != np.dtype(dtype):
                    raise self.error(f"entry {name!r} has an unexpected type {dt}, expected "
                                     f"{np.dtype(dtype)}")
                if shape is not None and (len(shp) != len(shape) or any(
                        e is not None and e != s for s, e in zip(shp, shape, strict=True))):
                    raise self.error(f"entry {name!r} has an unexpected shape {shp}, expected "
                                     f"{tuple('*' if e is None else e for e in shape)}")
                count = 1
                for d in shp:
                    count *= d
                nbytes = count * dt.itemsize
                info = self._infos[name]
                if hlen >= 0 and hlen + nbytes != info.file_size:
                    raise self.error(f"entry {name!r}: its header ({shp}, {dt}) does not "
                                     f"match its size in the archive ({info.file_size} bytes)")
                if nbytes > self.budget:
                    raise self.error(f"entry {name!r} is larger than the read budget")
                buf = bytearray(nbytes)
                view = memoryview(buf)
                got = 0
                while got < nbytes:
                    r = fp.readinto(view[got:got + (1 << 20)])  # type: ignore[attr-defined]
                    if not r:
                        raise self.error(f"entry {name!r} is truncated")
                    got += r
                if fp.read(1):  # also makes zipfile check the CRC at the end
                    raise self.error(f"entry {name!r} is longer than its header says")
            finally:
                fp.close()
        arr = np.frombuffer(buf, dtype=dt)
        return arr.reshape(shp, order="F" if fortran else "C").copy()

    def json_header(self, need: Iterable[str], kind: str, where: str) -> Any:
        """The parsed JSON entry ``header``, once every entry of ``need`` (and the header)
        is present. ValueError "<where> is not a readable <kind>: missing entries [...]",
        or "corrupt model header in <where>: ..." for text that is not JSON."""
        missing = sorted({"header", *need} - self.names)
        if missing:
            raise ValueError(f"{where} is not a readable {kind}: missing entries {missing}")
        try:
            return json.loads(self.read_text("header"))
        except (json.JSONDecodeError, RecursionError) as exc:
            raise ValueError(f"corrupt model header in {where}: {exc}") from None

    def read_text(self, name: str, max_chars: int = 1 << 20) -> str:
        """A 0-d unicode array (a JSON header) of at most ``max_chars`` characters."""
        shp, dt = self.info(name)
        if dt.kind != "U" or shp != ():
            raise self.error(f"entry {name!r} is not a text string")
        if dt.itemsize // 4 > max_chars:
            raise self.error(f"entry {name!r} is longer than {max_chars} characters")
        return str(self.read(name, dt, ()))
