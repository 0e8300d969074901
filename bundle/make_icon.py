#!/usr/bin/env python3
"""Draws the plugin icon (128x128 PNG, standard library only): a graph of blue sequential edges and
red crossover edges between sprite nodes, as the paper's Fig. 2. Run: bundle/make_icon.py OUT.png"""
import math, struct, sys, zlib

W = H = 128
px = [[(0, 0, 0, 0)] * W for _ in range(H)]

def blend(x, y, c, a):
    if 0 <= x < W and 0 <= y < H:
        r, g, b, al = px[y][x]
        na = a + al * (1 - a) / 255 * 255 / 255
        px[y][x] = (int(c[0] * a + r * (1 - a)), int(c[1] * a + g * (1 - a)), int(c[2] * a + b * (1 - a)), int(min(255, 255 * a + al * (1 - a))))

def disc(cx, cy, r, c):
    for y in range(int(cy - r - 1), int(cy + r + 2)):
        for x in range(int(cx - r - 1), int(cx + r + 2)):
            d = math.hypot(x + 0.5 - cx, y + 0.5 - cy)
            a = max(0.0, min(1.0, r - d + 0.5))
            if a > 0:
                blend(x, y, c, a)

def line(x0, y0, x1, y1, w, c):
    n = int(math.hypot(x1 - x0, y1 - y0) * 2) + 1
    for i in range(n + 1):
        t = i / n
        disc(x0 + (x1 - x0) * t, y0 + (y1 - y0) * t, w / 2, c)

# Rounded dark tile.
for y in range(H):
    for x in range(W):
        dx = max(0, abs(x + 0.5 - 64) - 52); dy = max(0, abs(y + 0.5 - 64) - 52)
        a = max(0.0, min(1.0, 10 - math.hypot(dx, dy) + 0.5))
        if a > 0:
            blend(x, y, (28, 32, 44), a)

nodes = [(24 + i * 16, 64 + 22 * math.sin(i * 0.9)) for i in range(6)]
for (x0, y0), (x1, y1) in zip(nodes, nodes[1:]):
    line(x0, y0, x1, y1, 4, (70, 140, 255))
line(nodes[0][0], nodes[0][1], nodes[4][0], nodes[4][1], 3, (235, 70, 60))
line(nodes[1][0], nodes[1][1], nodes[5][0], nodes[5][1], 3, (235, 70, 60))
for x, y in nodes:
    disc(x, y, 7, (245, 245, 240))
    disc(x, y, 4, (28, 32, 44))

raw = b"".join(b"\x00" + bytes(v for p in row for v in p) for row in px)
def chunk(t, d):
    return struct.pack(">I", len(d)) + t + d + struct.pack(">I", zlib.crc32(t + d) & 0xFFFFFFFF)
png = b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", W, H, 8, 6, 0, 0, 0)) + chunk(b"IDAT", zlib.compress(raw, 9)) + chunk(b"IEND", b"")
open(sys.argv[1], "wb").write(png)
