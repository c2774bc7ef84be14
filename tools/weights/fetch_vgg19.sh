#!/usr/bin/env bash
# `make weights-vgg19`: the paper's VGG-19 (torchvision IMAGENET1K_V1, torch-rgb) into DST.
# Needs the internet (download.pytorch.org), unlike `make weights`.
# Usage: fetch_vgg19.sh INSPECT_BINARY DST URL SHA256_OR_PREFIX
#  1. downloads URL into a temporary file next to DST (python3's urllib: no curl needed),
#  2. checks its SHA-256 against the pin BEFORE anything reads it: a full 64-hex digest, or the
#     8-hex prefix torchvision names its files by (`vgg19-dcbb9e9d.pth`), which is the check
#     torchvision itself makes (`check_hash=True`),
#  3. `inspect --import-to` takes the 16 conv layers (PyTorch importer) into a temporary file,
#  4. renames it to DST.
set -euo pipefail
inspect=$1 dst=$2 url=$3 want=$4
py=${PYTHON:-python3}
mkdir -p "$(dirname "$dst")"
part="$(dirname "$dst")/.part-$$-$(basename "$dst")"
src="$(dirname "$dst")/.download-$$-$(basename "$url")"
trap 'rm -f "$part" "$src"' EXIT
echo "downloading $url" >&2
"$py" - "$url" "$src" <<'PY'
import shutil, sys, urllib.request
url, out = sys.argv[1:]
with urllib.request.urlopen(url, timeout=60) as r, open(out, "wb") as f:
    shutil.copyfileobj(r, f, 1 << 20)
PY
got=$("$py" -c 'import hashlib,sys; h=hashlib.sha256(); f=open(sys.argv[1],"rb"); [h.update(b) for b in iter(lambda: f.read(1<<20), b"")]; print(h.hexdigest())' "$src")
if [[ $got != "$want"* ]]; then
    echo "$url: SHA-256 $got does not match the pinned $want: refusing it" >&2
    exit 2
fi
echo "$url: SHA-256 $got matches $want" >&2
"$inspect" "$src" --import-to "$part" --arch vgg19 --preprocessing torch-rgb \
    --source "torchvision VGG19 IMAGENET1K_V1 conv stack ($(basename "$url"), SHA-256 $got)" \
    --license "CC BY 4.0: VGG19 by Karen Simonyan and Andrew Zisserman, Visual Geometry Group, University of Oxford (arXiv:1409.1556)" >&2
mv -f "$part" "$dst"
echo "$dst: written" >&2
