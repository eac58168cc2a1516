"""Python mirror of the firmware's framed protocol (firmware/proto/proto.h, messages.h).

Standard library only. Specification: firmware/proto/README.md. tests/proto/test_hinfproto.py
checks that this module and the C++ codec produce and accept the same bytes.

Frame on the wire: 0x00 COBS(version type seq len payload crc16le) 0x00, CRC-16/CCITT-FALSE over
header and payload. Text (the ASCII console) and frames share the stream: a 0x00 starts a frame,
the next 0x00 ends it; bytes outside frames are console text.
"""

import struct

VERSION = 1
HEADER_BYTES = 4
CRC_BYTES = 2
MAX_PAYLOAD = 64
MAX_FRAME_BYTES = HEADER_BYTES + MAX_PAYLOAD + CRC_BYTES
MAX_ENCODED_BYTES = MAX_FRAME_BYTES + MAX_FRAME_BYTES // 254 + 1

# message types (messages.h: Msg)
GET_INFO = 0x01
START = 0x10
STOP = 0x11
CLEAR_FAULTS = 0x12
SET_SPEED = 0x13
SELECT_REF = 0x14
GET_STATUS = 0x15
GET_PARAMS = 0x16
SET_TELEMETRY = 0x17
GET_COUNTERS = 0x18
GET_FAULT = 0x19
PARAM_INFO = 0x20
PARAM_SET = 0x21
PARAM_SAVE = 0x22
IDENTIFY = 0x1A
GET_IDENTIFY = 0x1B
KEEPALIVE = 0x1C       # u16 timeout ms (0 = off, <= 60000); every valid frame refreshes the timer
EMERGENCY_STOP = 0x1D  # gates off at the next period, a waiting speed command dropped; any client
TELEMETRY = 0xC0
FAULT_EVENT = 0xC1
ERROR = 0xFF
RESPONSE_BIT = 0x80

REF_ZERO, REF_PAPER31_RPM, REF_PAPER31_RAD_S, REF_CONSTANT = 0, 1, 2, 3

ERROR_TEXT = {
    1: "bad_version (frame version is not 1)",
    2: "unknown_type (no such request)",
    3: "bad_length (payload length wrong for the type)",
    4: "out_of_range (a value outside its documented range)",
    5: "bad_state (not allowed in the drive's state)",
    6: "plan_failed (the jerk-limited move cannot be planned: limits or range)",
    7: "read_only (the parameter is fixed by the build)",
    8: "flash_failed (the flash write failed; the previous record stands)",
    9: "not_controller (another client controls the drive: hil's stream bridge)",
}
# decoder rejection reasons (proto.h: Reject), same indices
REJECT_COBS, REJECT_TRUNCATED, REJECT_OVERSIZED, REJECT_CRC, REJECT_VERSION = range(5)
REJECT_TEXT = ["malformed COBS", "truncated", "oversized", "CRC mismatch", "wrong protocol version"]

STATE_TEXT = ["idle", "offset_cal", "align", "run", "stop", "fault", "ident"]  # DriveState (firmware/drive/state.h)
# the firmware's fault table (firmware/drive/state.cpp), index = code; tests/proto/test_hinfproto.py
# checks both lists against it
FAULT_NAMES = ["none", "overcurrent", "bus_overvoltage", "bus_undervoltage", "offset_out_of_range", "break_input",
               "gates_refused", "stall", "open_phase", "table_check", "watchdog", "command_timeout", "loss_of_sync",
               "phase_sum", "overspeed", "bus_sensor_stuck", "bus_implausible"]
FAULT_TEXT = ["none", "overcurrent (software)", "bus overvoltage", "bus undervoltage",
              "current offset out of range", "break input (hardware trip)", "gates refused", "stall",
              "open phase (or current sensor stuck at zero)", "gain table check failed", "watchdog", "command timeout",
              "loss of synchronism (angle estimate inconsistent with the back-EMF)",
              "phase currents do not sum to zero (a phase shorted to ground, or a current sensor offset or stuck)",
              "overspeed", "bus voltage sensor stuck (reading unchanged while live)",
              "bus voltage reading implausible (the motor's voltage equation disagrees)"]


def fault_name(code):
    """The firmware's name of a fault code ("code N" for one this table does not know)."""
    return FAULT_NAMES[code] if 0 <= code < len(FAULT_NAMES) else "code %d" % code

MAX_SPEED_MRAD_S = 32767000
MIN_TELEMETRY_DECIMATION = 20
ANGLE_ERR_UNKNOWN = -2**31

COUNTER_NAMES = ["frames_ok", "rej_cobs", "rej_truncated", "rej_oversized", "rej_crc", "rej_version",
                 "unknown_type", "bad_length", "out_of_range", "bad_state", "plan_failed",
                 "binary_lines", "tx_short", "telemetry_overruns"]
# The telemetry payload, field by field in wire order (name, struct code; little-endian), as in
# firmware/proto/README.md. Programs read telemetry by these names (telemetry_row below), so a
# field the firmware adds is one more line here and shows up under its name everywhere: the
# name's unit suffix says how it converts (TELEMETRY_UNITS).
TELEMETRY_LAYOUT = [
    ("period", "I"), ("i_d_uA", "i"), ("i_q_uA", "i"), ("v_d_mV", "i"), ("v_q_mV", "i"),
    ("omega_hat_mrad_s", "i"), ("omega_ref_mrad_s", "i"), ("theta_hat_q32", "I"), ("v_bus_mV", "i"),
    ("state", "B"), ("fault", "B"), ("angle_err_urad", "i"), ("r_hat_mohm", "i"), ("l_hat_nH", "i"),
]
TELEMETRY_FIELDS = [name for name, _ in TELEMETRY_LAYOUT]
_TELEMETRY = struct.Struct("<" + "".join(code for _, code in TELEMETRY_LAYOUT))
_STATUS = struct.Struct("<BBBBIiiHBBIi")
_PARAMS = struct.Struct("<IBBBBiiiiiIIIHH")
_INFO = struct.Struct("<BBHI16s")
_FAULT = struct.Struct("<BBBxiIiiiii")
_PARAM_INFO = struct.Struct("<BBBBiiii20s8s")
_PARAM_SET = struct.Struct("<Bi")
_PARAM_SAVE = struct.Struct("<BII")
PARAM_READ_ONLY, PARAM_ON_OFF, PARAM_IDLE_ONLY = 1, 2, 4
TELEMETRY_BYTES = _TELEMETRY.size
assert _FAULT.size == 32 and _PARAM_INFO.size == 48 and _PARAM_SET.size == 5 and _PARAM_SAVE.size == 9
assert _TELEMETRY.size == 50 and _STATUS.size == 28 and _PARAMS.size == 44 and _INFO.size == 24

# Unit suffix of a telemetry field -> (suffix of its column, factor): i_d_uA -> i_d_A in A.
_RPM_PER_MRAD_S = 60.0 / (2 * 3.141592653589793) / 1000.0
TELEMETRY_UNITS = [
    ("_uA", "_A", 1e-6), ("_mV", "_V", 1e-3), ("_mrad_s", "_rpm", _RPM_PER_MRAD_S), ("_urad", "_rad", 1e-6),
    ("_q32", "_rad", 2 * 3.141592653589793 / 2**32), ("_mohm", "_ohm", 1e-3), ("_nH", "_H", 1e-9),
]
# An i32 field at this value is unknown (angle_err_urad: only the emulator knows the angle).
I32_UNKNOWN = -2**31


def _crc_table():
    t = []
    for i in range(16):
        c = i << 12
        for _ in range(4):
            c = ((c << 1) ^ 0x1021) if c & 0x8000 else (c << 1)
        t.append(c & 0xFFFF)
    return t


_CRC_T = _crc_table()


def crc16_ccitt_false(data, crc=0xFFFF):
    """CRC-16/CCITT-FALSE (poly 0x1021, init 0xFFFF, no reflection, xorout 0); check 0x29B1."""
    for b in data:
        crc = ((crc << 4) & 0xFFFF) ^ _CRC_T[((crc >> 12) ^ (b >> 4)) & 0xF]
        crc = ((crc << 4) & 0xFFFF) ^ _CRC_T[((crc >> 12) ^ b) & 0xF]
    return crc


def cobs_encode(data):
    out = bytearray([0])
    code_pos, code = 0, 1
    for b in data:
        if b == 0:
            out[code_pos] = code
            code_pos, code = len(out), 1
            out.append(0)
        else:
            out.append(b)
            code += 1
            if code == 0xFF:
                out[code_pos] = 0xFF
                code_pos, code = len(out), 1
                out.append(0)
    out[code_pos] = code
    return bytes(out)


def cobs_decode(data):
    """Returns the decoded bytes, or None if malformed (same rules as the firmware)."""
    out = bytearray()
    i, n = 0, len(data)
    while i < n:
        code = data[i]
        i += 1
        if code == 0:
            return None
        run = code - 1
        if run > n - i:
            return None
        chunk = data[i:i + run]
        if 0 in chunk:
            return None
        out += chunk
        i += run
        if code != 0xFF and i < n:
            out.append(0)
    return bytes(out)


def encode_frame(msg_type, seq, payload=b"", version=VERSION):
    if len(payload) > MAX_PAYLOAD:
        raise ValueError("payload of %d bytes exceeds the maximum %d" % (len(payload), MAX_PAYLOAD))
    raw = bytes([version & 0xFF, msg_type & 0xFF, seq & 0xFF, len(payload)]) + bytes(payload)
    raw += struct.pack("<H", crc16_ccitt_false(raw))
    return b"\x00" + cobs_encode(raw) + b"\x00"


class Frame:
    __slots__ = ("version", "type", "seq", "payload")

    def __init__(self, version, msg_type, seq, payload):
        self.version, self.type, self.seq, self.payload = version, msg_type, seq, payload

    def __repr__(self):
        return "Frame(type=0x%02x, seq=%d, payload=%s)" % (self.type, self.seq, self.payload.hex())


FRAME_TIMEOUT_US = 10000  # inter-byte timeout of a partial frame (proto.h kFrameTimeout_us)


def _is_text(b):
    return 0x20 <= b <= 0x7E or b in (0x09, 0x0D)


class Decoder:
    """Streaming decoder and text/frame demultiplexer (the firmware's FrameDecoder rules).

    feed(bytes, now_us=0) returns a list of events: ("text", byte), ("start",), ("frame", Frame),
    ("reject", reason, Frame or None), ("recovered", bytes): a partial frame that was console
    text (a newline or the length bound while every byte was text), given back before the byte
    that ended it (which follows as ("text", byte)). A byte more than FRAME_TIMEOUT_US after the
    previous one ends a partial frame first. counters: frames_ok and rejected[reason].
    """

    def __init__(self):
        self.in_frame = False
        self.buf = bytearray()
        self.text_like = True
        self.last_us = 0
        self.frames_ok = 0
        self.rejected = [0] * len(REJECT_TEXT)

    def _reject(self, reason, frame=None):
        self.rejected[reason] += 1
        return ("reject", reason, frame)

    def _finish(self):
        enc, self.buf = bytes(self.buf), bytearray()
        raw = cobs_decode(enc)
        if raw is None:
            return self._reject(REJECT_COBS)
        if len(raw) < HEADER_BYTES + CRC_BYTES:
            return self._reject(REJECT_TRUNCATED)
        n = raw[3]
        if n > MAX_PAYLOAD:
            return self._reject(REJECT_OVERSIZED)
        expect = HEADER_BYTES + n + CRC_BYTES
        if len(raw) < expect:
            return self._reject(REJECT_TRUNCATED)
        if len(raw) > expect:
            return self._reject(REJECT_OVERSIZED)
        if crc16_ccitt_false(raw[:HEADER_BYTES + n]) != struct.unpack_from("<H", raw, HEADER_BYTES + n)[0]:
            return self._reject(REJECT_CRC)
        f = Frame(raw[0], raw[1], raw[2], raw[HEADER_BYTES:HEADER_BYTES + n])
        if f.version != VERSION:
            return self._reject(REJECT_VERSION, f)
        self.frames_ok += 1
        return ("frame", f)

    def _recover(self, ev):
        ev.append(("recovered", bytes(self.buf)))
        self.buf = bytearray()
        self.in_frame = False

    def feed(self, data, now_us=0):
        ev = []
        for b in data:
            gap = (now_us - self.last_us) & 0xFFFFFFFF
            self.last_us = now_us
            if self.in_frame and gap > FRAME_TIMEOUT_US:
                if self.text_like and self.buf and b != 0:
                    self._recover(ev)
                    ev.append(("text", b))
                    continue
                if self.buf:
                    self.rejected[REJECT_TRUNCATED] += 1
                self.buf = bytearray()
                self.in_frame = False
            if not self.in_frame:
                if b != 0:
                    ev.append(("text", b))
                else:
                    self.in_frame, self.text_like = True, True
                    self.buf = bytearray()
                    ev.append(("start",))
            elif b != 0:
                # (the first byte may be a COBS code byte 0x0A: a newline ends nothing there)
                if self.text_like and ((b == 0x0A and self.buf) or len(self.buf) == MAX_ENCODED_BYTES):
                    self._recover(ev)
                    ev.append(("text", b))
                elif len(self.buf) == MAX_ENCODED_BYTES:
                    self.buf = bytearray()
                    self.in_frame = False
                    ev.append(self._reject(REJECT_OVERSIZED))
                else:
                    self.text_like = self.text_like and (_is_text(b) or (b == 0x0A and not self.buf))
                    self.buf.append(b)
            elif self.buf:
                self.in_frame = False
                ev.append(self._finish())
        return ev


# ---- payloads ----

def pack_i32(v):
    return struct.pack("<i", v)


def pack_select_ref(profile, arg):
    return struct.pack("<Bi", profile, arg)


def pack_keepalive(timeout_ms):
    return struct.pack("<H", timeout_ms)


def pack_set_telemetry(decimation):
    return struct.pack("<H", decimation)


def unpack_telemetry(p):
    """The fields of a telemetry payload by name. A longer payload (a firmware with more fields
    than this module knows) gives the known ones; a shorter one raises ValueError."""
    if len(p) < TELEMETRY_BYTES:
        raise ValueError("telemetry payload of %d bytes, expected %d" % (len(p), TELEMETRY_BYTES))
    return dict(zip(TELEMETRY_FIELDS, _TELEMETRY.unpack_from(p)))


def telemetry_columns():
    """Column names of telemetry_row, in wire order: period -> t_s, the unit-suffixed fields
    converted (TELEMETRY_UNITS), state and fault as they are."""
    cols = []
    for name in TELEMETRY_FIELDS:
        if name == "period":
            cols.append("t_s")
            continue
        for suffix, unit, _ in TELEMETRY_UNITS:
            if name.endswith(suffix):
                name = name[:-len(suffix)] + unit
                break
        cols.append(name)
    return cols


def telemetry_row(fields, f_pwm_Hz):
    """{column: value} of one frame's fields (unpack_telemetry): SI units, rpm for speeds, the
    period count as seconds; None for an unknown value (I32_UNKNOWN)."""
    row = {}
    for name, col in zip(TELEMETRY_FIELDS, telemetry_columns()):
        raw = fields[name]
        if name == "period":
            row[col] = raw / f_pwm_Hz
        elif raw == I32_UNKNOWN:
            row[col] = None
        else:
            factor = next((k for suffix, _, k in TELEMETRY_UNITS if name.endswith(suffix)), None)
            row[col] = raw * factor if factor is not None else raw
    return row


def wire_bytes(payload_len):
    """Bytes of a frame with this payload on the wire: delimiters, COBS overhead, header, CRC."""
    raw = HEADER_BYTES + payload_len + CRC_BYTES
    return 2 + raw + raw // 254 + 1


def pack_telemetry(d):
    return _TELEMETRY.pack(*[d[k] for k in TELEMETRY_FIELDS])


def unpack_status(p):
    k = ["state", "fault", "design", "ref_active", "n_periods", "omega_ref_mrad_s", "omega_hat_mrad_s",
         "telemetry_decimation", "speed_cmd_pending", "constant_ref", "telemetry_sent", "constant_target_mrad_s"]
    return dict(zip(k, _STATUS.unpack(p)))


def unpack_params(p):
    k = ["f_pwm_Hz", "pole_pairs", "design", "ref_start_slot", "constant_ref", "constant_target_mrad_s",
         "scale_rpm_Q24", "scale_rad_s_Q24", "a_max_Q12_radps2", "j_max_Q8_radps3", "R_uohm", "L_nH", "phi_uWb",
         "telemetry_decimation", "min_telemetry_decimation"]
    return dict(zip(k, _PARAMS.unpack(p)))


def unpack_info(p):
    v, pp, mind, f, name = _INFO.unpack(p)
    return {"version": v, "pole_pairs": pp, "min_telemetry_decimation": mind, "f_pwm_Hz": f,
            "name": name.rstrip(b"\x00").decode("ascii", "replace")}


def unpack_counters(p):
    return dict(zip(COUNTER_NAMES, struct.unpack("<%dI" % (len(p) // 4), p)))


def unpack_error(p):
    return {"request": p[0], "code": p[1], "detail": p[2], "text": ERROR_TEXT.get(p[1], "unknown error %d" % p[1])}


def unpack_fault(p):
    """get_fault reply / fault_event: the latched code now and the last fault's snapshot."""
    k = ["latched", "code", "state_before", "detail", "n_periods", "i_a_uA", "i_b_uA", "i_c_uA", "v_bus_mV",
         "omega_mrad_s"]
    d = dict(zip(k, _FAULT.unpack(p)))
    d["latched_name"], d["name"] = fault_name(d["latched"]), fault_name(d["code"])
    d["text"] = FAULT_TEXT[d["code"]] if d["code"] < len(FAULT_TEXT) else d["name"]
    return d


def pack_param_info(index):
    return struct.pack("<B", index)


def pack_param_set(index, value):
    return _PARAM_SET.pack(index, value)


def unpack_param_info(p):
    """A parameter: value, min, max, default are counts of 10^-decimals unit."""
    idx, count, flags, dec, value, lo, hi, default, name, unit = _PARAM_INFO.unpack(p)
    return {"index": idx, "count": count, "flags": flags, "decimals": dec, "value": value, "min": lo, "max": hi,
            "default": default, "name": name.rstrip(b"\x00").decode("ascii", "replace"),
            "unit": unit.rstrip(b"\x00").decode("ascii", "replace")}


def unpack_param_set(p):
    idx, value = _PARAM_SET.unpack(p)
    return {"index": idx, "value": value}


def unpack_param_save(p):
    copy, seq, length = _PARAM_SAVE.unpack(p)
    return {"copy": copy, "seq": seq, "length": length}
