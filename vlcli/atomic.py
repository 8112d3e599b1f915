"""Writing files so that a failure leaves nothing half-written."""

from __future__ import annotations

import os
import tempfile
from pathlib import Path
from typing import Callable

from vlcli.errors import InputError, VlError


def umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def same_file(a: str | Path, b: str | Path) -> bool:
    """Whether ``a`` and ``b`` name one existing file (a write to one would overwrite the
    other); False when either does not exist."""
    try:
        return os.path.samefile(a, b)
    except OSError:
        return False


def atomic_write(path: str | Path, write: Callable[[Path], None]) -> None:
    """Call ``write(tmp)`` on a temporary file beside ``path``, then rename it over ``path``;
    on any failure the temporary file is removed and ``path`` is left as it was."""
    path = Path(path)
    try:
        fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=path.suffix, dir=path.parent or ".")
    except OSError as exc:
        raise InputError(f"cannot write here: {exc.strerror}", source=str(path)) from None
    os.close(fd)
    try:
        os.chmod(tmp, 0o666 & ~umask())  # as a plain open() would, not mkstemp's 0600
        write(Path(tmp))
        os.replace(tmp, path)
    except OSError as exc:
        raise InputError(f"cannot write: {exc.strerror}", source=str(path)) from None
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)


class Staging:
    """Several files written to temporary names beside their targets, then moved into place
    together by :meth:`commit`: a failure before it (a folder that cannot be written, a full
    disk) leaves every target as it was, and nothing half-written is left behind.

    ``with Staging() as stage: stage.write(target, fill); ...; stage.commit()``, ``fill(tmp)``
    writing the file's content to the temporary path ``tmp``."""

    def __init__(self) -> None:
        self._staged: list[tuple[str, Path]] = []
        self._placed: list[Path] = []

    def __enter__(self) -> "Staging":
        return self

    def write(self, target: str | Path, fill: Callable[[Path], None]) -> None:
        target = Path(target)
        if target.is_dir():
            raise InputError("cannot write: it is a directory", source=str(target))
        try:
            fd, tmp = tempfile.mkstemp(dir=target.parent, prefix=f".{target.name}.",
                                       suffix=".part")
        except OSError as exc:
            raise InputError(f"cannot write: {exc.strerror or exc}", source=str(target)) from None
        os.close(fd)
        self._staged.append((tmp, target))
        try:
            fill(Path(tmp))
        except OSError as exc:
            raise VlError(f"{target}: cannot write: {exc.strerror or exc}") from None

    def commit(self) -> None:
        try:
            for tmp, target in self._staged:
                os.chmod(tmp, 0o666 & ~umask())
                os.replace(tmp, target)
                self._placed.append(target)
        except OSError as exc:
            for placed in self._placed:
                placed.unlink(missing_ok=True)
            raise VlError(f"cannot write {target}: {exc.strerror or exc}") from None
        self._staged = []

    def __exit__(self, *exc) -> None:
        for tmp, _ in self._staged:
            Path(tmp).unlink(missing_ok=True)
