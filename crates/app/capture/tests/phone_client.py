"""A phone written with python-socketio (not by us) against the capture server.

argv: URL TOKEN JPEG_PATH. Prints "ok <check>" per check, "ALL OK" at the end; exits 1
on the first failure. The Rust test then checks the files on disk.
"""
import struct
import sys
import time

import socketio

URL, TOKEN, JPEG_PATH = sys.argv[1], sys.argv[2], sys.argv[3]
failures = []


def check(name, cond, detail=""):
    if not cond:
        print(f"FAIL {name}: {detail}", flush=True)
        sys.exit(1)
    print(f"ok {name}", flush=True)


def try_connect(auth):
    c = socketio.Client(reconnection=False)
    errors = []
    c.on("connect_error", lambda data: errors.append(str(data)))
    try:
        c.connect(URL, auth=auth, transports=["websocket"], wait_timeout=5)
    except socketio.exceptions.ConnectionError as e:
        return None, str(e) + " " + " ".join(errors)
    return c, ""


c, err = try_connect(None)
check("no token refused", c is None and "token" in err, err)
c, err = try_connect({"token": "0" * 32})
check("wrong token refused", c is None and "wrong pairing token" in err, err)

sio = socketio.Client(reconnection=False)
paired = {}
requests = []


@sio.on("paired")
def on_paired(data):
    paired.update(data)


@sio.on("start_request")
def on_start(data):
    requests.append(data)


sio.connect(URL, auth={"token": TOKEN, "device": "python-socketio test phone"}, transports=["websocket"], wait_timeout=5)
for _ in range(100):
    if paired:
        break
    time.sleep(0.02)
check("paired event", paired.get("max_unacked_frames", 0) >= 1 and paired.get("imu_columns") == 17, str(paired))


def call(event, *args):
    return sio.call(event, args if len(args) != 1 else args[0], timeout=10)


W, H = 8, 6
JPEG = open(JPEG_PATH, "rb").read()  # a real 8x6 JPEG written by the Rust test
INTR = struct.pack("<9f", 430.0, 0, 0, 0, 430.0, 0, 4.0, 3.0, 1.0)
# A raw simd_float3x3: three columns of four floats (the fourth is padding).
INTR48 = struct.pack("<12f", 430.0, 0, 0, 0, 0, 430.0, 0, 0, 4.0, 3.0, 1.0, 0)


def depth(k):
    return struct.pack(f"<{W*H}f", *[0.25 + 0.001 * (i + k) for i in range(W * H)])


def header(n, t, w=W, h=H, enc="float32"):
    return {"n": n, "timestamp_ns": str(t), "depth": {"width": w, "height": h, "encoding": enc}}


r = call("frame", header(0, 1), JPEG, depth(0), INTR)
check("frame before scan_start refused", r["ok"] is False and "scan_start" in r["error"], str(r))

for bad in ["../evil", "a/b", "x\x07y", "..", "a_b", ""]:
    r = call("scan_start", {"label": bad, "side": "L", "capture": "H"})
    check(f"label {bad!r} refused", r["ok"] is False and "label" in r["error"], str(r))
r = call("scan_start", {"label": "P01", "side": "X", "capture": "H"})
check("bad side refused", r["ok"] is False, str(r))
r = call("scan_start", {"label": "P01", "side": "L", "capture": "H", "nonsense": 1})
check("unknown field refused", r["ok"] is False, str(r))
r = call("scan_start", {"label": "P01", "side": "L", "capture": "H", "meta_json": "[1, 2"})
check("malformed meta_json refused", r["ok"] is False and "meta_json" in r["error"], str(r))

r = call("scan_start", {"label": "P01", "side": "L", "capture": "H", "feature_card": False})
check("scan_start", r["ok"] is True and r["scan"] == "P01_L_H", str(r))
r = call("scan_start", {"label": "P01", "side": "L", "capture": "H"})
check("second scan_start while running refused", r["ok"] is False, str(r))

t0 = 1_000_000_000_000
for n in range(5):
    r = call("frame", header(n, t0 + n * 100_000_000), JPEG, depth(n), INTR)
    check(f"frame {n}", r["ok"] is True and r["n"] == n, str(r))
r = call("frame", header(2, t0), JPEG, depth(0), INTR)
check("duplicate frame refused", r["ok"] is False and "already" in r["error"], str(r))
r = call("frame", header(5, t0), JPEG, depth(0)[:-4], INTR)
check("short depth refused", r["ok"] is False and "bytes" in r["error"], str(r))
r = call("frame", header(5, t0), b"GIF89a" + JPEG, depth(0), INTR)
check("non-JPEG refused", r["ok"] is False and "JPEG" in r["error"], str(r))
r = call("frame", header(5, t0), JPEG, depth(0), INTR[:20])
check("bad intrinsics refused", r["ok"] is False and "intrinsics" in r["error"], str(r))
r = call("frame", {"n": 5}, JPEG, depth(0), INTR)
check("malformed header refused", r["ok"] is False and "expected" in r["error"], str(r))
r = call("frame", header(6, t0), b"\xff\xd8" + bytes(300_000), depth(0), INTR)
check("oversized JPEG refused", r["ok"] is False and "exceeds" in r["error"], str(r))

rows = b"".join(struct.pack("<q16d", t0 + 10_000_000 * i, *([0.5] * 16)) for i in range(20))
r = call("imu", {"rows": 20}, rows)
check("imu block", r["ok"] is True and r["rows"] == 20, str(r))
r = call("imu", {"rows": 3}, rows[:100])
check("torn imu block refused", r["ok"] is False, str(r))
r = call("joints", {"lines": 1}, b"1 0 0 0 0 0 0\n")
check("joints block", r["ok"] is True, str(r))

r = call("scan_stop", {})
check("scan_stop", r["ok"] is True and r["frames"] == 5 and r["imu_rows"] == 20 and r["complete"] is True, str(r))

# P01-2, no meta_json: the scan's first frame (float16 4x3 next to the 8x6 JPEG)
# fixes its depth layout, and the stored meta.json must say so.
r = call("scan_start", {"label": "P01", "side": "L", "capture": "H"})
check("same name gets a suffix", r["ok"] is True and r["scan"] == "P01-2_L_H", str(r))


def depth16(k, w=4, h=3):
    return struct.pack(f"<{w*h}e", *[0.25 + 0.01 * (i + k) for i in range(w * h)])


for n in range(3):
    r = call("frame", header(n, t0 + n * 100_000_000, 4, 3, "float16"), JPEG, depth16(n), INTR48)
    check(f"float16 frame {n} with 48-byte intrinsics", r["ok"] is True and r["n"] == n, str(r))
r = call("frame", header(3, t0 + 300_000_000, 4, 3, "float32"), JPEG, struct.pack("<12f", *([0.3] * 12)), INTR)
check("float32 frame in a float16 scan refused",
      r["ok"] is False and "encoding float32" in r["error"] and "float16" in r["error"], str(r))
r = call("frame", header(3, t0 + 300_000_000, 8, 6, "float16"), JPEG, depth16(0, 8, 6), INTR)
check("frame of another depth size refused", r["ok"] is False and "size 8x6" in r["error"], str(r))
r = call("scan_stop", {})
check("float16 scan_stop", r["ok"] is True and r["frames"] == 3, str(r))

# P03: the phone's meta_json says nothing about depth; float16 frames make the
# server add the depth keys to it.
r = call("scan_start", {"label": "P03", "side": "L", "capture": "H",
                        "meta_json": '{"format": "fit2ear-recording/1", "device": "phone text"}'})
check("scan_start with meta_json lacking depth", r["ok"] is True and r["scan"] == "P03_L_H", str(r))
for n in range(2):
    r = call("frame", header(n, t0 + n * 100_000_000, 4, 3, "float16"), JPEG, depth16(n), INTR)
    check(f"P03 float16 frame {n}", r["ok"] is True, str(r))
r = call("scan_stop", {})
check("P03 scan_stop", r["ok"] is True and r["frames"] == 2, str(r))

r = call("scan_start", {"label": "P04", "side": "L", "capture": "H", "meta_json": '{"depth": {"encoding": "int8"}}'})
check("unknown depth encoding in meta_json refused", r["ok"] is False and "depth.encoding" in r["error"], str(r))

# P02: meta_json declares float16 4x3, so even a first float32 frame is refused.
meta = '{"format": "fit2ear-recording/1", "depth": {"width": 4, "height": 3, "encoding": "float16", "unit": "m"}}'
r = call("scan_start", {"label": "P02", "side": "L", "capture": "H", "meta_json": meta})
check("scan_start declaring float16", r["ok"] is True and r["scan"] == "P02_L_H", str(r))
r = call("frame", header(0, t0), JPEG, depth(0), INTR)
check("float32 frame against a float16 meta_json refused",
      r["ok"] is False and "meta.json" in r["error"], str(r))
r = call("frame", header(0, t0, 4, 3, "float16"), JPEG, depth16(0), INTR)
check("declared float16 frame", r["ok"] is True, str(r))
r = call("scan_stop", {})
check("P02 scan_stop", r["ok"] is True and r["frames"] == 1, str(r))

# P05, no meta_json, cut off below after one float16 frame: the provisional
# meta.json left behind must already declare float16.
r = call("scan_start", {"label": "P05", "side": "L", "capture": "H"})
check("P05 scan_start", r["ok"] is True and r["scan"] == "P05_L_H", str(r))
r = call("frame", header(0, t0, 4, 3, "float16"), JPEG, depth16(0), INTR)
check("P05 float16 frame", r["ok"] is True, str(r))

# A message over the server's size limit: the server drops the connection.
disconnected = []
sio.on("disconnect", lambda *a: disconnected.append(True))
try:
    sio.emit("frame", (header(1, t0), JPEG, bytes(3_000_000), INTR))
except Exception:
    pass
for _ in range(200):
    if disconnected or not sio.connected:
        break
    time.sleep(0.02)
check("oversized message drops the connection", bool(disconnected) or not sio.connected)
print("ALL OK", flush=True)
