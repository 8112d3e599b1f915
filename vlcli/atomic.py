"""Writing files so that a failure leaves nothing half-written."""

from __future__ import annotations

import os
import tempfile
from pathlib import Path
from typing import Callable

from vlcli.errors import InputError


def umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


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
