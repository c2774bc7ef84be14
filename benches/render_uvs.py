#!/usr/bin/env python3
"""Bench helper: copy an OBJ adding spherical UVs (u = azimuth, v = polar angle around the
bounding-box centre), for meshes that have no UV layout yet. Benchmark use only: spherical UVs
have a seam and pole distortion, which do not matter for timing the rasterizer."""
import math, sys

src, dst = sys.argv[1], sys.argv[2]
verts, faces = [], []
for line in open(src):
    p = line.split()
    if not p:
        continue
    if p[0] == 'v':
        verts.append(tuple(float(x) for x in p[1:4]))
    elif p[0] == 'f':
        faces.append([int(t.split('/')[0]) for t in p[1:]])
lo = [min(v[k] for v in verts) for k in range(3)]
hi = [max(v[k] for v in verts) for k in range(3)]
c = [(a + b) / 2 for a, b in zip(lo, hi)]
with open(dst, 'w') as out:
    for v in verts:
        out.write('v %r %r %r\n' % v)
    for v in verts:
        d = [v[k] - c[k] for k in range(3)]
        r = math.sqrt(sum(x * x for x in d)) or 1.0
        u = 0.5 + math.atan2(d[0], d[2]) / (2 * math.pi)
        w = 1.0 - math.acos(max(-1.0, min(1.0, d[1] / r))) / math.pi
        out.write('vt %r %r\n' % (u, w))
    for f in faces:
        idx = [i if i > 0 else len(verts) + 1 + i for i in f]
        out.write('f ' + ' '.join('%d/%d' % (i, i) for i in idx) + '\n')
