#!/usr/bin/env python3
"""The baseline of `make bench-synth`: one step of plain dense 2D Gatys texture synthesis in
PyTorch on the CPU (forward + backward to the image through the VGG16 conv stack with average
pooling, Gram loss over every conv and pool output, Adam update, clamp), on an image with a given
number of pixels, with a given number of threads. The same weights file as surftex (native
safetensors, read here with numpy), the same caffe-bgr preprocessing, the same loss.

Prints one JSON line: seconds_per_step and cpu_seconds_per_step (medians over the timed
steps), pixels, threads, torch. `--device cuda` runs the same step on the GPU (`make bench-gpu`):
then the line also has the card's name and the peak memory torch allocated on it.
"""
import argparse, json, math, struct, time

import numpy as np
import torch
import torch.nn.functional as F


def read_safetensors(path):
    with open(path, "rb") as f:
        n = struct.unpack("<Q", f.read(8))[0]
        header = json.loads(f.read(n))
        data = f.read()
    out = {}
    for k, v in header.items():
        if k == "__metadata__":
            continue
        assert v["dtype"] == "F32", k
        a, b = v["data_offsets"]
        out[k] = torch.from_numpy(np.frombuffer(data[a:b], dtype="<f4").reshape(v["shape"]).copy())
    return out


BLOCKS = [2, 2, 3, 3, 3]


def features(w, x):
    """Every conv (after ReLU) and pool output, in network order."""
    outs = []
    for b, n in enumerate(BLOCKS):
        for i in range(n):
            name = f"block{b + 1}_conv{i + 1}"
            x = F.relu(F.conv2d(x, w[name + ".weight"], w[name + ".bias"], padding=1))
            outs.append(x)
        x = F.avg_pool2d(x, 2)
        outs.append(x)
    return outs


def grams(outs):
    gs = []
    for f in outs:
        c = f.shape[1]
        m = f.reshape(c, -1)
        gs.append(m @ m.t() / m.shape[1])
    return gs


def preprocess(rgb):
    # RGB [0,1] -> BGR x255 minus the Caffe means.
    bgr = rgb.flip(1) * 255.0
    mean = torch.tensor([103.939, 116.779, 123.68], device=rgb.device).view(1, 3, 1, 1)
    return bgr - mean


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--weights", required=True)
    ap.add_argument("--pixels", type=int, required=True, help="pixels of the synthesized image (a square of this area)")
    ap.add_argument("--threads", type=int, required=True)
    ap.add_argument("--steps", type=int, default=5)
    ap.add_argument("--warmup", type=int, default=2)
    ap.add_argument("--device", default="cpu", help="cpu, or cuda for the GPU baseline of make bench-gpu")
    args = ap.parse_args()
    dev = torch.device(args.device)
    sync = torch.cuda.synchronize if dev.type == "cuda" else (lambda: None)
    torch.set_num_threads(args.threads)
    torch.manual_seed(0)
    w = {k: v.to(dev) for k, v in read_safetensors(args.weights).items()}
    side = int(round(math.sqrt(args.pixels)))
    with torch.no_grad():
        target = grams(features(w, preprocess(torch.rand(1, 3, 256, 256).to(dev))))
    x = (torch.rand(1, 3, side, side) * 0.2).to(dev).requires_grad_(True)
    if dev.type == "cuda":
        torch.cuda.reset_peak_memory_stats(dev)
    opt = torch.optim.Adam([x], lr=0.1)
    times, cpu = [], []
    for step in range(args.warmup + args.steps):
        sync()
        t0, c0 = time.perf_counter(), time.process_time()
        opt.zero_grad()
        gs = grams(features(w, preprocess(x)))
        loss = sum(((g - t) ** 2).mean() for g, t in zip(gs, target)) / len(gs)
        loss.backward()
        opt.step()
        with torch.no_grad():
            x.clamp_(0.0, 1.0)
        sync()
        if step >= args.warmup:
            times.append(time.perf_counter() - t0)
            cpu.append(time.process_time() - c0)
    times.sort()
    cpu.sort()
    extra = {}
    if dev.type == "cuda":
        extra = {"device_name": torch.cuda.get_device_name(dev), "peak_memory_mb": torch.cuda.max_memory_allocated(dev) / 2**20}
    print(json.dumps({
        "device": str(dev),
        **extra,
        "seconds_per_step": times[len(times) // 2],
        "cpu_seconds_per_step": cpu[len(cpu) // 2],
        "pixels": side * side,
        "threads": args.threads,
        "torch": torch.__version__,
        "mkldnn": torch.backends.mkldnn.is_available(),
    }))


if __name__ == "__main__":
    main()
