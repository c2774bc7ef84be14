#!/usr/bin/env python3
"""Check an imported default VGG16 before it takes its final name (`make weights`).

Standard library only (a fresh machine has python3 but no numpy). Reads the native safetensors
header and the first biases of block1_conv1, which are Keras' ImageNet VGG16's, and the
architecture / preprocessing metadata. Usage: check_default.py FILE
"""
import json
import struct
import sys

EXPECTED_BIAS = [0.73429835, 0.09340367, 0.06775674, 0.8862966]


def main(path):
    with open(path, "rb") as f:
        (n,) = struct.unpack("<Q", f.read(8))
        header = json.loads(f.read(n))
        base = 8 + n
        meta = header.get("__metadata__", {})
        problems = []
        if meta.get("architecture") != "vgg16":
            problems.append(f"architecture {meta.get('architecture')!r}, expected 'vgg16'")
        if meta.get("preprocessing") != "caffe-bgr":
            problems.append(f"preprocessing {meta.get('preprocessing')!r}, expected 'caffe-bgr'")
        convs = [k for k in header if k.endswith(".weight")]
        if len(convs) != 13:
            problems.append(f"{len(convs)} conv layers, expected 13")
        info = header.get("block1_conv1.bias")
        if info is None:
            problems.append("no block1_conv1.bias")
        else:
            start = info["data_offsets"][0]
            f.seek(base + start)
            got = struct.unpack("<4f", f.read(16))
            if any(abs(g - e) > 1e-6 * max(1.0, abs(e)) for g, e in zip(got, EXPECTED_BIAS)):
                problems.append(f"block1_conv1 bias begins {list(got)}, expected {EXPECTED_BIAS}: not Keras' ImageNet VGG16")
    if problems:
        for p in problems:
            print(f"{path}: {p}", file=sys.stderr)
        sys.exit(2)
    print(f"{path}: VGG16 conv stack, caffe-bgr, block1_conv1 bias matches Keras' ImageNet VGG16", file=sys.stderr)


if __name__ == "__main__":
    main(sys.argv[1])
