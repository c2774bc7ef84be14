#!/usr/bin/env python3
"""Write a strongly oriented exemplar: 256x256 PNG of blue/white vertical bands, period 32 px
(standard library only). Usage: benches/stripes.py OUT.png"""
import math, struct, sys, zlib

W = H = 256
rows = []
for y in range(H):
    r = bytearray([0])
    for x in range(W):
        s = 1.0 if 0.5 + 0.5 * math.cos(2 * math.pi * x / 32) > 0.5 else 0.0
        r += bytes((int(20 + 215 * s), int(40 + 195 * s), int(110 + 140 * s)))
    rows.append(bytes(r))


def chunk(t, d):
    return struct.pack(">I", len(d)) + t + d + struct.pack(">I", zlib.crc32(t + d) & 0xFFFFFFFF)


png = b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", W, H, 8, 2, 0, 0, 0))
png += chunk(b"IDAT", zlib.compress(b"".join(rows), 9)) + chunk(b"IEND", b"")
open(sys.argv[1], "wb").write(png)
