"""MAVLink 2 message signing keys, read from a key file.

A key file holds one of: the 32-byte secret itself (raw), the secret as 64 hex digits, or a
passphrase, hashed with SHA-256 into the secret exactly as MAVProxy's ``signing setup
PASSPHRASE`` does, so a vehicle set up from MAVProxy and vl share the same key.
"""

from __future__ import annotations

import hashlib
import re
import time
from pathlib import Path

from vlcli.errors import InputError

KEY_LEN = 32
_EPOCH_2015_S = 1420070400  # MAVLink signing timestamps count 10 µs units from 2015-01-01


def load_key(path: str | Path, *, option: str = "--signing-key") -> bytes:
    """The 32-byte secret in ``path``."""
    p = Path(path)
    try:
        raw = p.read_bytes()
    except OSError as exc:
        raise InputError(f"cannot read signing key: {exc.strerror}", source=str(p),
                         field=option) from None
    if len(raw) == KEY_LEN and not _is_text(raw):
        return raw
    try:
        text = raw.decode("utf-8").strip()
    except UnicodeDecodeError:
        raise InputError(f"a key file holds 32 raw bytes, 64 hex digits or a passphrase; this "
                         f"one has {len(raw)} bytes that are none of these", source=str(p),
                         field=option) from None
    if not text:
        raise InputError("empty signing key file", source=str(p), field=option)
    if re.fullmatch(r"[0-9a-fA-F]{64}", text):
        return bytes.fromhex(text)
    return hashlib.sha256(text.encode("utf-8")).digest()


def _is_text(raw: bytes) -> bool:
    """Printable ASCII, line ends and tabs allowed (a 31-character passphrase and a newline
    is a passphrase, not a raw key)."""
    try:
        text = raw.decode("ascii")
    except UnicodeDecodeError:
        return False
    return all(c.isprintable() or c in "\t\r\n" for c in text)


def initial_timestamp() -> int:
    """Now, in MAVLink signing units (10 µs since 2015-01-01)."""
    return int(max(0.0, time.time() - _EPOCH_2015_S) * 100_000)


def setup_signing(conn, key: bytes, *, link_id: int = 0, accept_unsigned=None) -> None:
    """Sign everything ``conn`` sends and accept only messages signed with ``key``.

    ``accept_unsigned(msg_id) -> bool`` may let some unsigned messages through.
    """
    callback = None
    if accept_unsigned is not None:
        def callback(_mav, msg_id):
            return bool(accept_unsigned(msg_id))
    conn.setup_signing(key, sign_outgoing=True, allow_unsigned_callback=callback,
                       initial_timestamp=initial_timestamp(), link_id=link_id)
