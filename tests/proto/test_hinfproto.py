#!/usr/bin/python3
"""tools/hinfproto.py against the firmware codec (tests/proto/proto_vectors.cpp), both directions.

usage: test_hinfproto.py <path to proto_vectors>
  1. the C++ encoder's vectors: Python encodes the same (type, seq, payload) to the same bytes,
     and decodes the C++ bytes to the same fields; the CRC check value is the same;
  2. a random stream of frames, corrupted frames and text, built in Python, is decoded by the
     C++ decoder and by the Python decoder: the event sequences must be identical.
Exits non-zero with a message on the first difference.
"""
import os
import random
import subprocess
import sys

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "tools"))
import hinfproto as hp  # noqa: E402


def fail(msg):
    print("FAIL: " + msg)
    sys.exit(1)


def main():
    if len(sys.argv) != 2 or sys.argv[1].startswith("-"):
        help_ = len(sys.argv) == 2 and sys.argv[1] in ("-h", "--help")
        print(__doc__, file=sys.stdout if help_ else sys.stderr)
        sys.exit(0 if help_ else 2)
    exe = sys.argv[1]
    if hp.crc16_ccitt_false(b"123456789") != 0x29B1:
        fail("Python CRC check value")
    out = subprocess.run([exe, "emit"], check=True, capture_output=True, text=True, timeout=30).stdout
    n_frames = 0
    for line in out.splitlines():
        f = line.split()
        if f[0] == "crc":
            if int(f[2], 16) != hp.crc16_ccitt_false(bytes.fromhex(f[1])):
                fail("CRC differs: " + line)
        elif f[0] == "frame":
            t, s = int(f[1]), int(f[2])
            payload = b"" if f[3] == "-" else bytes.fromhex(f[3])
            wire = bytes.fromhex(f[4])
            mine = hp.encode_frame(t, s, payload)
            if mine != wire:
                fail("encoding differs for %s:\n  C++    %s\n  Python %s" % (line, wire.hex(), mine.hex()))
            ev = [e for e in hp.Decoder().feed(wire) if e[0] == "frame"]
            if len(ev) != 1 or (ev[0][1].type, ev[0][1].seq, ev[0][1].payload) != (t, s, payload):
                fail("Python cannot decode the C++ frame " + line)
            n_frames += 1
    if n_frames < 8:
        fail("expected at least 8 vectors from the C++ side, got %d" % n_frames)

    # the fault table: every firmware code has the same name and text in hinfproto
    faults = subprocess.run([exe, "faults"], check=True, capture_output=True, text=True, timeout=30).stdout.splitlines()
    if len(faults) != len(hp.FAULT_NAMES) or len(hp.FAULT_TEXT) != len(hp.FAULT_NAMES):
        fail("firmware has %d fault codes, hinfproto %d names / %d texts" % (len(faults), len(hp.FAULT_NAMES),
                                                                              len(hp.FAULT_TEXT)))
    for line in faults:
        _, code, name, text = line.split(" ", 3)
        if hp.FAULT_NAMES[int(code)] != name or hp.FAULT_TEXT[int(code)] != text:
            fail("fault %s: firmware '%s' (%s), hinfproto '%s' (%s)" % (code, name, text, hp.FAULT_NAMES[int(code)],
                                                                       hp.FAULT_TEXT[int(code)]))

    # random stream: valid frames, corruptions, text, in one byte stream
    rng = random.Random(5)
    chunks = []
    for _ in range(3000):
        kind = rng.randrange(9)
        payload = bytes(rng.randrange(256) for _ in range(rng.randrange(hp.MAX_PAYLOAD + 1)))
        w = bytearray(hp.encode_frame(rng.randrange(256), rng.randrange(256), payload,
                                      version=hp.VERSION if kind != 5 else 2))
        if kind == 1:  # flip a bit inside
            k = rng.randrange(1, len(w) - 1)
            w[k] ^= 1 << rng.randrange(8)
        elif kind == 2:  # cut short, then a delimiter
            w = w[:rng.randrange(1, len(w) - 1)] + b"\x00"
        elif kind == 3:  # text line
            w = bytearray(b"speed rpm %d\n" % rng.randrange(-3000, 3000))
        elif kind == 4:  # garbage bytes with zeros
            w = bytearray(rng.choice([0, rng.randrange(256)]) for _ in range(rng.randrange(1, 100)))
        elif kind == 6:  # oversized run: non-text (dropped at the length bound) or text (given back)
            w = bytearray(b"\x00" + bytes([rng.choice([0x01, 0x41])]) * rng.randrange(hp.MAX_ENCODED_BYTES, 300) + b"\x00")
        elif kind == 8:  # a stray delimiter before a text line: the line is given back
            w = bytearray(b"\x00speed rpm %d\n" % rng.randrange(-3000, 3000))
        chunks.append(bytes(w))
    stream = b"".join(chunks)
    lines = [stream[i:i + 100].hex() for i in range(0, len(stream), 100)]
    cpp = subprocess.run([exe, "decode"], input="\n".join(lines) + "\n", check=True, capture_output=True, text=True,
                         timeout=60).stdout.splitlines()
    py = []
    for e in hp.Decoder().feed(stream):
        if e[0] == "text":
            py.append("text %02x" % e[1])
        elif e[0] == "start":
            py.append("start")
        elif e[0] == "frame":
            py.append("frame %d %d %s" % (e[1].type, e[1].seq, e[1].payload.hex() or "-"))
        elif e[0] == "recovered":
            py.append("recover %s" % (e[1].hex() or "-"))
        else:
            py.append("reject %d" % e[1])
    if cpp != py:
        for k, (a, b) in enumerate(zip(cpp, py)):
            if a != b:
                fail("decoders differ at event %d: C++ '%s', Python '%s'" % (k, a, b))
        fail("decoders differ in length: C++ %d events, Python %d" % (len(cpp), len(py)))
    kinds = {e.split()[0] + (" " + e.split()[1] if e.startswith("reject") else "") for e in py}
    for need in ["frame", "text", "recover", "reject 0", "reject 1", "reject 2", "reject 3", "reject 4"]:
        if need not in kinds:
            fail("the random stream did not exercise '%s'" % need)
    print("ok: %d C++ vectors encode identically; %d events of a %d-byte mixed stream decode identically; "
          "%d fault names agree" % (n_frames, len(py), len(stream), len(faults)))


if __name__ == "__main__":
    main()
