"""MAVLink 2 signing: key files as MAVProxy makes them, and a signed vehicle refusing strangers."""

import hashlib

import pytest

from vlcli.errors import InputError
from vlcli.mavlink.link import Link
from vlcli.mavlink.signing import load_key


def test_key_file_forms(tmp_path):
    secret = bytes(range(32))
    (tmp_path / "raw.key").write_bytes(secret)
    (tmp_path / "hex.key").write_text(secret.hex().upper() + "\n")
    (tmp_path / "pass.key").write_text("correct horse battery staple\n")
    assert load_key(tmp_path / "raw.key") == secret
    assert load_key(tmp_path / "hex.key") == secret
    # MAVProxy's `signing setup PASSPHRASE`: SHA-256 of the passphrase
    passphrase = hashlib.sha256(b"correct horse battery staple").digest()
    assert load_key(tmp_path / "pass.key") == passphrase


def test_bad_key_files(tmp_path):
    (tmp_path / "empty.key").write_text("  \n")
    (tmp_path / "binary.key").write_bytes(b"\xff\xfe\x00" * 5)
    with pytest.raises(InputError, match="empty.key: --signing-key: empty signing key file"):
        load_key(tmp_path / "empty.key")
    with pytest.raises(InputError, match="binary.key: --signing-key: a key file holds 32 raw"):
        load_key(tmp_path / "binary.key")
    with pytest.raises(InputError, match="missing.key: --signing-key: cannot read signing key"):
        load_key(tmp_path / "missing.key")


def test_signed_vehicle_obeys_only_signed_commands(sim, tmp_path):
    key = hashlib.sha256(b"vl").digest()
    server = sim(signing_key=key)
    address = server.endpoints[0].address
    with Link.open(address, signing_key=key) as link:
        assert link.telemetry().heartbeat is not None
        assert link.set_mode("LOITER") == 0  # signed: obeyed
        assert link.wait_for(lambda t: t.mode == "LOITER", 2)
    with Link.open(address) as stranger:  # reads the vehicle (its messages are signed, not secret)
        assert stranger.set_mode("GUIDED", wait_s=0.5) is None  # ...but is not obeyed
    (tmp_path / "wrong.key").write_text("not the key")
    with pytest.raises(InputError, match=r"no heartbeat from the vehicle within 0.5 s \(\d+ "
                                         "messages failed the signature check"):
        Link.open(address, signing_key=tmp_path / "wrong.key", heartbeat_timeout_s=0.5)
    assert server.vehicle.mode == 5  # still LOITER
