#!/usr/bin/env python3
"""`make bench`: print every stage's benchmark figures as one report.

Each `bench-<stage>` target prints its own table (figures next to their baseline and goal, as
ratios); `make bench` saves each output under DIR/<stage>.txt and this script puts the tables
together, leaving out the build chatter (cargo, make, pip).
"""
import pathlib
import re
import sys

NOISE = re.compile(r"^\s*(Compiling|Finished|Running|Downloaded|Downloading|Updating|Locking|Blocking|"
                   r"Fresh|Checking|warning:|cargo |make\[|\$\(|benches/|tools/|target/|\+ )")


def main() -> None:
    out = pathlib.Path(sys.argv[1])
    stages = sys.argv[2:]
    print("=" * 100)
    print("surftex benchmarks (each figure beside its baseline or goal; ratios < 1 beat the baseline)")
    for stage in stages:
        path = out / f"{stage}.txt"
        print("-" * 100)
        print(f"[{stage}]  (full log: {path})")
        if not path.is_file():
            print("  (no output)")
            continue
        for line in path.read_text(errors="replace").splitlines():
            if line.strip() and not NOISE.match(line):
                print("  " + line)
    print("=" * 100)


if __name__ == "__main__":
    main()
