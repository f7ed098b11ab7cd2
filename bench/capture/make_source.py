"""Writes a 640x480 source recording for the load benchmark (argv[1] = folder).

20 frames at 10 Hz: a JPEG-framed payload of ~60 KB with a real SOF0 header
(the server stores bytes, it does not decode them), float32 depth, the
intrinsics, int64 ns times, and 100 Hz IMU rows.
"""
import os
import struct
import sys

import numpy as np

out = sys.argv[1]
os.makedirs(out, exist_ok=True)
rng = np.random.default_rng(7)
W, H = 640, 480
t0 = 1_000_000_000
sof = b"\xff\xc0" + struct.pack(">HBHHB", 17, 8, H, W, 3) + bytes(9)
for n in range(20):
    body = rng.integers(0, 255, 60_000, dtype=np.uint8).tobytes().replace(b"\xff", b"\xfe")
    open(f"{out}/image_{n}.jpeg", "wb").write(b"\xff\xd8" + sof + b"\xff\xda\x00\x02" + body + b"\xff\xd9")
    depth = (0.25 + 0.05 * rng.random((H, W))).astype("<f4")
    open(f"{out}/depth_{n}.data", "wb").write(depth.tobytes())
    open(f"{out}/intrinsic_{n}.data", "wb").write(struct.pack("<9f", 437, 0, 0, 0, 437, 0, 320, 240, 1))
    open(f"{out}/time_{n}.data", "wb").write(struct.pack("<q", t0 + n * 100_000_000))
with open(f"{out}/IMU.data", "wb") as f:
    for i in range(200):
        f.write(struct.pack("<q16d", t0 + i * 10_000_000, *([0.0] * 2 + [-1.0] + [0.0] * 13)))
