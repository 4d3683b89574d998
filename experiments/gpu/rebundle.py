"""Repack the GPU wheel bundles (.gpu/b1, b2, ...) so that no bundle is over --max-bytes.

    python experiments/gpu/rebundle.py .gpu [--max-bytes 20400000]

One `run` call carries the working tree and one bundle, 64 MiB (67,108,864 bytes) at most, so the
bundle limit is what the tree leaves. The small wheels go first (largest first, each into the first
bundle with room); the warp wheel, joined from its current parts, then fills the room left in order,
as parts ``NAME.part.00``, ``.01``, ... (``.gpu/install.sh`` joins them from whichever bundles hold
them). The joined wheel's SHA-256 is checked against the reassembled parts before the old bundles go.
"""

from __future__ import annotations

import argparse
import hashlib
import re
import shutil
import sys
import tempfile
from pathlib import Path

PART = re.compile(r"^(?P<name>.+\.whl)\.part\.(?P<index>\d\d)$")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("root", type=Path, help="the folder that holds b1, b2, ... (.gpu)")
    ap.add_argument("--max-bytes", type=int, default=20_400_000, help="bytes per bundle, at most")
    a = ap.parse_args(argv)
    bundles = sorted((p for p in a.root.glob("b[0-9]*") if p.is_dir()), key=lambda p: int(p.name[1:]))
    if not bundles:
        print(f"error: {a.root}: no bundle folders b1, b2, ...", file=sys.stderr)
        return 2
    files = [f for b in bundles for f in b.iterdir()]
    parts: dict[str, dict[int, Path]] = {}
    wheels = []
    for f in files:
        m = PART.match(f.name)
        if m:
            parts.setdefault(m["name"], {})[int(m["index"])] = f
        elif f.suffix == ".whl":
            wheels.append(f)
    # Everything is checked before the first file moves: a refusal leaves the bundles as they were.
    for name, by_index in parts.items():
        if sorted(by_index) != list(range(len(by_index))):
            print(f"error: {name}: parts {sorted(by_index)} are not 00..{len(by_index) - 1:02d}", file=sys.stderr)
            return 2
    for w in wheels:
        if w.stat().st_size > a.max_bytes:
            print(f"error: {w}: {w.stat().st_size} bytes, more than --max-bytes {a.max_bytes}", file=sys.stderr)
            return 2
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        joined = {}
        for name, by_index in parts.items():
            with open(tmp / name, "wb") as out:
                for i in range(len(by_index)):
                    out.write(by_index[i].read_bytes())
            joined[name] = hashlib.sha256((tmp / name).read_bytes()).hexdigest()
        for w in wheels:
            shutil.move(str(w), tmp / w.name)
        for f in files:
            f.unlink(missing_ok=True)
        load: list[int] = []
        plan: list[list[tuple[str, int, int]]] = []  # per bundle: (file, offset, length); offset -1 = whole wheel
        for w in sorted(wheels, key=lambda w: -(tmp / w.name).stat().st_size):
            size = (tmp / w.name).stat().st_size
            i = next((i for i, used in enumerate(load) if used + size <= a.max_bytes), len(load))
            if i == len(load):
                load.append(0)
                plan.append([])
            plan[i].append((w.name, -1, size))
            load[i] += size
        for name in joined:
            total, pos, i = (tmp / name).stat().st_size, 0, 0
            while pos < total:
                if i == len(load):
                    load.append(0)
                    plan.append([])
                n = min(a.max_bytes - load[i], total - pos)
                if n > 0:
                    plan[i].append((name, pos, n))
                    load[i] += n
                    pos += n
                i += 1
        for b in bundles:
            b.rmdir()
        counters = dict.fromkeys(joined, 0)
        for i, items in enumerate(plan):
            d = a.root / f"b{i + 1}"
            d.mkdir()
            for name, offset, n in items:
                if offset < 0:
                    shutil.move(str(tmp / name), d / name)
                    continue
                with open(tmp / name, "rb") as src:
                    src.seek(offset)
                    (d / f"{name}.part.{counters[name]:02d}").write_bytes(src.read(n))
                counters[name] += 1
        for name, digest in joined.items():
            h = hashlib.sha256()
            for k in range(counters[name]):
                h.update(next(a.root.glob(f"b*/{name}.part.{k:02d}")).read_bytes())
            if h.hexdigest() != digest:
                print(f"error: {name}: the new parts do not join to the old wheel", file=sys.stderr)
                return 1
    for i, used in enumerate(load):
        print(f"b{i + 1}: {used} bytes")
    return 0


if __name__ == "__main__":
    sys.exit(main())
