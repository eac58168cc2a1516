#!/usr/bin/python3
"""Writes the checked-in seed corpus of the libFuzzer targets (tests/fuzz/corpus/<target>/).

Run from anywhere with /usr/bin/python3; rewrites the files (deterministic). Seeds are small:
one valid instance of each message, some broken ones, console lines, and gain-table blobs.
"""
import os
import struct
import sys
import zlib

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(HERE, "..", "..", "tools"))
import hinfproto as hp  # noqa: E402

if len(sys.argv) > 1:  # no options: --help says what it does, anything else is a usage error
    print(__doc__ + "\nusage: make_corpus.py [--help]\nexit status: 0 written; 2 usage error.",
          file=sys.stdout if sys.argv[1] in ("-h", "--help") else sys.stderr)
    sys.exit(0 if sys.argv[1] in ("-h", "--help") and len(sys.argv) == 2 else 2)


def write(target, name, data):
    d = os.path.join(HERE, "corpus", target)
    os.makedirs(d, exist_ok=True)
    with open(os.path.join(d, name), "wb") as f:
        f.write(data)


requests = {
    "info": hp.encode_frame(hp.GET_INFO, 1),
    "start": hp.encode_frame(hp.START, 2),
    "stop": hp.encode_frame(hp.STOP, 3),
    "clear": hp.encode_frame(hp.CLEAR_FAULTS, 4),
    "speed": hp.encode_frame(hp.SET_SPEED, 5, hp.pack_i32(52360)),
    "speed_neg": hp.encode_frame(hp.SET_SPEED, 6, hp.pack_i32(-31416)),
    "ref_const": hp.encode_frame(hp.SELECT_REF, 7, hp.pack_select_ref(hp.REF_CONSTANT, 100000)),
    "ref_paper": hp.encode_frame(hp.SELECT_REF, 8, hp.pack_select_ref(hp.REF_PAPER31_RPM, 1 << 24)),
    "status": hp.encode_frame(hp.GET_STATUS, 9),
    "params": hp.encode_frame(hp.GET_PARAMS, 10),
    "telemetry": hp.encode_frame(hp.SET_TELEMETRY, 11, hp.pack_set_telemetry(20)),
    "counters": hp.encode_frame(hp.GET_COUNTERS, 12),
    "keepalive": hp.encode_frame(hp.KEEPALIVE, 13, hp.pack_keepalive(20)),
    "estop": hp.encode_frame(hp.EMERGENCY_STOP, 14),
}
for k, v in requests.items():
    write("frame_decoder", k, v)
write("frame_decoder", "mixed", b"status\n" + requests["speed"] + b"run\n" + requests["stop"][:-3] + b"\x00")
write("frame_decoder", "bad_version", hp.encode_frame(hp.START, 1, version=2))
write("frame_decoder", "max_payload", hp.encode_frame(0x42, 77, bytes(range(1, 65))))

# mixed stream: byte 0 mode (bit 0 run first, bit 1 the probe is a frame), byte 1 chunk size
write("stream", "stray_zero_then_text", b"\x01\x05\x00status\nspeed rad_s 5\n")
write("stream", "partial_frame", b"\x03\x1f" + requests["speed"][:5])
write("stream", "endless_frame", b"\x01\x1f\x00" + bytes([0x01]) * 120 + b"run\n")
write("stream", "text_and_frames", b"\x02\x07ref zero\n" + requests["start"] + b"\x00keepalive 50\n" + requests["status"] +
      b"sta")
write("stream", "long_line", b"\x00\x1f" + b"x" * 200 + b"\n" + requests["telemetry"])

# handler: byte 0 mode (bit 0 run first, bit 1 short writes), byte 1 chunk size
write("frames_handler", "idle_sequence", b"\x00\x07" + requests["speed"] + requests["start"] + requests["status"])
write("frames_handler", "run_speed", b"\x01\x0f" + requests["telemetry"] + requests["speed"] + requests["speed_neg"] +
      requests["counters"])
write("frames_handler", "run_stop_clear", b"\x01\x1f" + requests["stop"] + requests["clear"] + requests["ref_paper"] +
      requests["start"])
write("frames_handler", "short_writes", b"\x03\x05" + requests["telemetry"] + requests["params"] + b"status\n")
write("frames_handler", "console_mix", b"\x00\x03ref constant rpm 300\nrun\n" + requests["info"] + b"speed rpm 50\n")

# ASCII: byte 0 mode (bit 0 run first)
write("ascii", "setup", b"\x00id\nmotor 4.3 0.00359 0.0245 1 1.1e-06 0.000157 0.03675\ndesign pi\nangle true\n"
      b"ref paper31 rpm 1\nlimits 500 2e4\nrun\nstatus\n")
write("ascii", "run_speed", b"\x01speed rad_s 50\nspeed rpm -300\nstatus\nstop\nclear\n")
write("ascii", "refs", b"\x00ref constant rad_s 2.5e1\nref zero\nref paper31 rad_s -0.5\nspeed rpm 1e3\nrun\n")
write("ascii", "errors", b"\x00bogus\nref paper31 furlongs\nlimits -5 2e4\nmotor 1 2\nspeed rpm 1e99\n")


def table_blob(mode, points, entries, name=b"robust", fix=True):
    hdr = struct.pack("<IBHHbII", 1, 2, points, entries, 10, 50000, 1)
    grid = b"".join(struct.pack("<i", 1000 * k - 3000) for k in range(points))
    shifts = bytes([20] * entries)
    mant = b"".join(struct.pack("<i", (k * 7919 + e * 104729) % 2000001 - 1000000)
                    for k in range(points) for e in range(entries))
    payload = hdr + name + b"\x00" + grid + shifts + mant
    crc = zlib.crc32(payload) & 0xFFFFFFFF  # CRC-32 (IEEE 802.3) as util/crc32.h
    return bytes([mode]) + payload + struct.pack("<I", crc if fix else crc ^ 1)


write("gain_table", "small_ok", table_blob(0, 3, 2))
write("gain_table", "fix_crc", table_blob(1, 5, 4))
write("gain_table", "bad_crc", table_blob(0, 4, 3, fix=False))
write("gain_table", "flags_required", table_blob(3, 2, 1))
write("gain_table", "paper", table_blob(0, 9, 6, name=b"paper"))
print("corpus written to", os.path.join(HERE, "corpus"))
