"""Files a user gives and files graspkb writes: hashing, atomic replacement, aliasing.

Every output graspkb writes goes through :func:`atomic_write`: the bytes go to a
temporary file in the destination's own folder, are flushed to disk and renamed over the
destination, so a reader (or a crash, or a full disk) sees the old file or the new one,
never half of one. A write that fails names the destination, not the temporary file.
:func:`same_file` tells whether two paths are one file (through links too), so that no
command writes its output over one of its inputs.
"""

from __future__ import annotations

import contextlib
import hashlib
import os
import tempfile
from collections.abc import Iterator
from pathlib import Path
from typing import IO, Any

__all__ = ["atomic_write", "file_sha256", "same_file"]


def file_sha256(path: str | Path) -> str:
    """SHA-256 hex digest of a file's bytes.

    Parameters
    ----------
    path : str or Path
        The file to hash; read in 1 MiB blocks, so its size does not matter.

    Returns
    -------
    str
        64 lowercase hexadecimal characters.

    Raises
    ------
    OSError
        ``path`` does not exist or cannot be read (``FileNotFoundError``, ...).
    """
    digest = hashlib.sha256()
    with Path(path).open("rb") as fh:
        for block in iter(lambda: fh.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest()


def same_file(a: str | Path, b: str | Path) -> bool:
    """True when ``a`` and ``b`` name the same existing file (hard or symbolic links included).

    Parameters
    ----------
    a, b : str or Path
        The two paths to compare (an output and an input, typically).

    Returns
    -------
    bool
        True when both exist and are one file; False when either does not exist (or
        cannot be examined), so a new output never counts as one of the inputs.
    """
    try:
        return os.path.samefile(a, b)
    except OSError:
        return False


def _named(exc: OSError, path: Path) -> OSError:
    """The same error class and errno, with the destination as its file name."""
    return type(exc)(exc.errno, exc.strerror or str(exc), str(path))


def _umask() -> int:
    """The process's current umask (read by setting it and putting it back)."""
    mask = os.umask(0)
    os.umask(mask)
    return mask


@contextlib.contextmanager
def atomic_write(path: str | Path, mode: str = "wb", **kwargs: Any) -> Iterator[IO[Any]]:
    """Open ``path`` for writing so that it is replaced whole or not at all.

    Parameters
    ----------
    path : str or Path
        Destination. A device or pipe that exists (``/dev/null``, ``/dev/stdout``) is
        written directly: it cannot be renamed over.
    mode : {"wb", "w"}
        Binary or text.
    **kwargs
        Passed to :func:`open` (``encoding``, ``newline``).

    Yields
    ------
    file object
        Write to it; on leaving the block without an exception the data are flushed,
        ``fsync``-ed and renamed onto ``path`` (keeping an existing file's permission
        bits). On an exception the temporary file is removed and ``path`` is unchanged;
        an ``OSError`` (a full disk: ``No space left on device``) names ``path``.

    Raises
    ------
    ValueError
        ``mode`` is neither ``"wb"`` nor ``"w"``.
    OSError
        The temporary file cannot be created, written or renamed; the error names ``path``.
    """
    if mode not in ("wb", "w"):
        raise ValueError(f"atomic_write mode must be 'wb' or 'w', got {mode!r}")
    path = Path(path)
    if path.exists() and not path.is_file() and not path.is_dir():
        with open(path, mode, **kwargs) as fh:  # a device or a pipe
            yield fh
        return
    folder = path.parent if str(path.parent) else Path(".")
    try:
        fd, tmp_name = tempfile.mkstemp(dir=folder, prefix=f".{path.name}.", suffix=".part")
    except OSError as exc:
        raise _named(exc, path) from None
    tmp = Path(tmp_name)
    try:
        with os.fdopen(fd, mode, **kwargs) as fh:
            yield fh
            fh.flush()
            os.fsync(fh.fileno())
        with contextlib.suppress(OSError):  # mkstemp's 0600: the replaced file's, or umask's
            os.chmod(tmp, path.stat().st_mode & 0o7777 if path.exists() else 0o666 & ~_umask())
        os.replace(tmp, path)
    except OSError as exc:
        tmp.unlink(missing_ok=True)
        raise _named(exc, path) from None
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
