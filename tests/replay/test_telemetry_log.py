"""Reading a flight's telemetry log (vlcli.replay.telemetry_log): the dataflash log's binary
and text forms alike, a damaged or cut-off log kept as far as it is whole (and pymavlink's
per-byte complaints kept off the terminal), files that are no log refused in one line, and a
log's path never taken for a program or a socket."""

import math

import pytest

from support.dataflash import ATT, RFND, DataflashTextWriter
from support.replay_media import rocking_rpy, write_bin, write_tlog
from vlcli.errors import InputError
from vlcli.replay.telemetry_log import read_telemetry

OFFSET_S = 3.0
END_S = 12.0
RECORDS = int(END_S / 0.02)


def slant(t):
    return 1.5 + 0.1 * t


@pytest.fixture
def bin_log(tmp_path):
    return write_bin(tmp_path / "flight.bin", OFFSET_S, END_S, height_m=slant)


def check_attitude(store, times):
    for t in times:
        att = store.attitude_at(t, vehicle_clock=True, max_gap_s=0.1)
        want = rocking_rpy(t - OFFSET_S)
        assert att.roll_rad == pytest.approx(want[0], abs=2e-4)
        assert att.pitch_rad == pytest.approx(want[1], abs=2e-4)
        assert math.remainder(att.yaw_rad - want[2], 2 * math.pi) == pytest.approx(0, abs=3e-4)


def test_a_text_dataflash_log_reads_as_the_binary_one(tmp_path, bin_log):
    text = tmp_path / "flight.log"
    with DataflashTextWriter(text) as log:
        log.define(*ATT)
        log.define(*RFND)
        for k in range(RECORDS):
            t = k * 0.02
            r, p, y = (math.degrees(a) for a in rocking_rpy(t - OFFSET_S))
            log.write("ATT", TimeUS=round(t * 1e6), Roll=r, Pitch=p, Yaw=y % 360, AEKF=3)
            log.write("RFND", TimeUS=round(t * 1e6) + 300, Instance=0, Dist=slant(t - OFFSET_S),
                      Stat=4, Orient=25, Quality=100)
    from_text, info_text = read_telemetry(text)
    from_bin, info_bin = read_telemetry(bin_log)
    assert info_text["attitude"] == info_bin["attitude"] == RECORDS
    check_attitude(from_text, [0.5, 3.3, 7.77, 11.0])
    for t in (1.0, 5.5, 9.9):
        assert from_text.rangefinder_at(t, vehicle_clock=True).distance_m == pytest.approx(
            from_bin.rangefinder_at(t, vehicle_clock=True).distance_m, abs=0.006)


def test_a_damaged_stretch_is_stepped_over_and_counted_without_a_flood(tmp_path, bin_log,
                                                                       capfd):
    data = bin_log.read_bytes()
    damaged = tmp_path / "damaged.bin"
    cut = data.index(b"\xa3\x95", len(data) // 3)  # at a record's start
    damaged.write_bytes(data[:cut] + bytes(1000) + data[cut:])
    capfd.readouterr()
    store, info = read_telemetry(damaged)
    said = capfd.readouterr()
    assert said.out == "" and said.err == ""  # DFReader said "bad header" 1000 times
    assert info["attitude"] == RECORDS
    assert info["left_out"] == ["1000 bytes that are no dataflash record (damaged or foreign "
                                "data)"]
    check_attitude(store, [1.0, 6.0, 11.5])


def test_a_log_cut_off_mid_record_keeps_its_whole_records(tmp_path, bin_log):
    data = bin_log.read_bytes()
    cut = tmp_path / "cut.bin"
    half = data.index(b"\xa3\x95", len(data) // 2)
    cut.write_bytes(data[:half + 11])  # a record's first 11 bytes
    store, info = read_telemetry(cut)
    assert 0.4 * RECORDS < info["attitude"] < 0.6 * RECORDS
    check_attitude(store, [0.1, info["end_s"] - 0.1])


def test_a_tlog_in_a_folder_named_bin_is_read_not_run(tmp_path):
    # mavutil.mavlink_connection runs any path with /bin/ in it as a program
    folder = tmp_path / "bin"
    folder.mkdir()
    tlog = write_tlog(folder / "flight.tlog", OFFSET_S, END_S)
    store, info = read_telemetry(tlog)
    assert info["attitude"] == RECORDS
    check_attitude(store, [0.5, 6.25, 11.0])


@pytest.mark.parametrize("name, content, message", [
    ("empty.bin", b"", "the file is empty"),
    ("noise.bin", bytes(range(256)) * 8, "no attitude in this telemetry log"),
    ("notes.log", b"these are my notes\n", "a .log must be a dataflash text log"),
    ("noise.tlog", b"\x01\x02" * 400, "no attitude in this telemetry log"),
])
def test_files_that_are_no_log_are_refused_by_name(tmp_path, capfd, name, content, message):
    path = tmp_path / name
    path.write_bytes(content)
    with pytest.raises(InputError) as err:
        read_telemetry(path)
    assert str(err.value).startswith(f"{path}: --telemetry: {message}")
    said = capfd.readouterr()
    assert said.out == "" and said.err == ""


def test_the_suffix_is_read_in_any_case(tmp_path, bin_log):
    upper = tmp_path / "00000042.BIN"  # as an autopilot's SD card names them
    upper.write_bytes(bin_log.read_bytes())
    store, info = read_telemetry(upper)
    assert info["attitude"] == RECORDS
    check_attitude(store, [2.0, 8.0])
