"""ArduPilot dataflash (``.bin``) logs written byte for byte as AP_Logger writes them.

pymavlink only reads these (DFReader); its ``make_msgbuf`` needs a reader's parsed formats, so
the writer is here. Every record is ``0xA3 0x95 <type>`` then the packed fields, little-endian,
no padding. Type 128 (FMT) defines each type: ``Type,Length,Name,Format,Columns`` packed as
``BBnNZ`` (Length counts the 3 header bytes). The format letters and their scales are
AP_Logger's (libraries/AP_Logger/LogStructure.h): ``c``/``C`` int16/uint16 in hundredths,
``e``/``E`` int32/uint32 in hundredths, ``L`` int32 in 1e-7 degrees, ``n``/``N``/``Z`` char[4]
/[16]/[64]."""

from __future__ import annotations

import struct

HEAD = b"\xa3\x95"
FMT_TYPE = 128
STRUCT = {"b": "b", "B": "B", "h": "h", "H": "H", "i": "i", "I": "I", "f": "f", "d": "d",
          "n": "4s", "N": "16s", "Z": "64s", "c": "h", "C": "H", "e": "i", "E": "I",
          "L": "i", "M": "B", "q": "q", "Q": "Q"}
SCALE = {"c": 100, "C": 100, "e": 100, "E": 100, "L": 1e7}

# the messages as ArduPilot defines them (AP_AHRS/LogStructure.h, AP_Logger/LogStructure.h)
ATT = ("ATT", "QffffffB", "TimeUS,DesRoll,Roll,DesPitch,Pitch,DesYaw,Yaw,AEKF")  # 4.5+: deg
ATT_LEGACY = ("ATT", "QccccCCCC",  # up to 4.4: centidegrees, Yaw 0-359.99
              "TimeUS,DesRoll,Roll,DesPitch,Pitch,DesYaw,Yaw,ErrRP,ErrYaw")
RFND = ("RFND", "QBCBBb", "TimeUS,Instance,Dist,Stat,Orient,Quality")  # Dist in cm
PARM = ("PARM", "QNff", "TimeUS,Name,Value,Default")
RANGEFINDER_GOOD = 4  # RangeFinder::Status::Good
ROTATION_PITCH_270 = 25  # facing down


class DataflashWriter:
    """``define`` a message type once, then ``write`` records of it (values in the log's
    units: degrees, metres, as DFReader gives them back)."""

    def __init__(self, path):
        self._f = open(path, "wb")
        self._formats: dict[str, tuple[int, str, list[str]]] = {}
        self._define(FMT_TYPE, "FMT", "BBnNZ", "Type,Length,Name,Format,Columns")

    def define(self, name: str, fmt: str, columns: str, type_id: int | None = None) -> None:
        type_id = type_id if type_id is not None else 129 + len(self._formats) - 1
        self._define(type_id, name, fmt, columns)

    def _define(self, type_id: int, name: str, fmt: str, columns: str) -> None:
        length = 3 + struct.calcsize("<" + "".join(STRUCT[c] for c in fmt))
        assert len(columns.split(",")) == len(fmt) and length < 256
        self._formats[name] = (type_id, fmt, columns.split(","))
        self._record("FMT", [type_id, length, name, fmt, columns])

    def write(self, name: str, **values) -> None:
        _, fmt, columns = self._formats[name]
        assert set(values) <= set(columns), set(values) - set(columns)
        self._record(name, [values.get(c, 0) for c in columns])

    def write_raw(self, data: bytes) -> None:
        self._f.write(data)

    def _record(self, name: str, values: list) -> None:
        type_id, fmt, _ = self._formats[name]
        packed = []
        for letter, v in zip(fmt, values):
            if STRUCT[letter].endswith("s"):
                packed.append(v.encode("ascii") if isinstance(v, str) else v)
            elif letter in SCALE:
                packed.append(int(round(v * SCALE[letter])))
            elif STRUCT[letter] in "fd":
                packed.append(float(v))
            else:
                packed.append(int(v))
        body = struct.pack("<" + "".join(STRUCT[c] for c in fmt), *packed)
        self._f.write(HEAD + bytes([type_id]) + body)

    def close(self) -> None:
        self._f.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


class DataflashTextWriter(DataflashWriter):
    """The same log in the text form (``.log``) MAVProxy and Mission Planner export: one line
    a record, ``NAME, v1, v2, ...``, values in display units (degrees, metres)."""

    def __init__(self, path):
        self._f = open(path, "w", encoding="ascii")
        self._formats = {}
        self._define(FMT_TYPE, "FMT", "BBnNZ", "Type,Length,Name,Format,Columns")

    def _record(self, name: str, values: list) -> None:
        self._f.write(", ".join([name, *(str(v) for v in values)]) + "\n")

    def write_raw(self, data: bytes) -> None:
        raise TypeError("a text log holds lines")
