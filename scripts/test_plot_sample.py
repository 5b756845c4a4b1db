#!/usr/bin/env python3
"""Self-contained check of scripts/plot_sample.py.

Builds a synthetic entangle-sample JSON (helical and straight fibres, one
wrapped across a periodic face) in a temporary folder, runs plot_sample.py
on it with the interpreter running this file, and checks the PNG and the
error handling.  Usage: python3 scripts/test_plot_sample.py
Last line printed: "N passed, M failed"; exit status 0 only if M == 0.
"""

import json
import math
import os
import subprocess
import sys
import tempfile
import time

HERE = os.path.dirname(os.path.abspath(__file__))
SCRIPT = os.path.join(HERE, "plot_sample.py")

try:
    import numpy as np
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.image as mimage
except ImportError as e:  # pragma: no cover
    print(f"test_plot_sample: cannot import numpy/matplotlib with {sys.executable}: {e}")
    print("0 passed, 1 failed")
    sys.exit(1)

passed = 0
failed = 0


def check(name, cond, detail=""):
    global passed, failed
    if cond:
        passed += 1
        print(f"PASS {name}")
    else:
        failed += 1
        print(f"FAIL {name}" + (f": {detail}" if detail else ""))


def run(*args, timeout=120):
    t0 = time.perf_counter()
    p = subprocess.run([sys.executable, SCRIPT, *args], capture_output=True,
                       text=True, timeout=timeout)
    return p, time.perf_counter() - t0


def helix(centre, axis, radius, pitch, turns, n):
    t = np.linspace(0.0, 2.0 * math.pi * turns, n)
    a = np.asarray(axis, dtype=float)
    a /= np.linalg.norm(a)
    u = np.cross(a, [0.0, 0.0, 1.0] if abs(a[2]) < 0.9 else [1.0, 0.0, 0.0])
    u /= np.linalg.norm(u)
    v = np.cross(a, u)
    s = (t - t.mean()) * pitch / (2.0 * math.pi)
    return (np.asarray(centre) + np.outer(np.cos(t), u) * radius
            + np.outer(np.sin(t), v) * radius + np.outer(s, a))


def make_sample(path):
    box = [1.0, 1.0, 0.8]
    curves = [
        helix([0.5, 0.5, 0.4], [1, 0, 0], 0.12, 0.18, 4.5, 120),
        helix([0.3, 0.6, 0.4], [0, 1, 0], 0.08, 0.15, 5.0, 100),
        helix([0.7, 0.3, 0.4], [0, 0, 1], 0.10, 0.14, 4.0, 90),
        np.linspace([0.05, 0.1, 0.1], [0.95, 0.9, 0.7], 12),
        np.linspace([0.9, 0.1, 0.2], [0.1, 0.85, 0.25], 10),
        np.linspace([0.2, 0.9, 0.7], [0.8, 0.9, 0.1], 15),
    ]
    # a straight fibre wrapped across the periodic x faces (coordinates jump)
    xs = (np.linspace(0.6, 1.4, 20)) % 1.0
    curves.append(np.column_stack([xs, np.full(20, 0.2), np.full(20, 0.6)]))
    fibres = []
    for i, c in enumerate(curves):
        c = np.clip(c, 0.0, box)
        fibres.append({"id": i, "radius": 0.02 if i < 3 else 0.015,
                       "elements": len(c) - 1, "points": c.round(6).tolist()})
    data = {
        "format": "entangle-sample", "format_version": 1,
        "box": box, "seed": 7,
        "fibres": fibres,
        "pairs": [{"axis": "x", "a": {"fibre": 6, "end": "end"},
                   "b": {"fibre": 6, "end": "start"}}],
        "generator": {"note": "extra keys are ignored"},
    }
    with open(path, "w") as f:
        json.dump(data, f)


def check_png(name, path, size):
    if not os.path.isfile(path):
        check(f"{name}: PNG exists", False, path)
        return
    check(f"{name}: PNG exists", True)
    with open(path, "rb") as f:
        magic = f.read(8)
    check(f"{name}: PNG signature", magic == b"\x89PNG\r\n\x1a\n", repr(magic))
    try:
        img = mimage.imread(path)
    except Exception as e:  # noqa: BLE001
        check(f"{name}: readable by matplotlib.image.imread", False, str(e))
        return
    check(f"{name}: shape", img.ndim == 3 and img.shape[:2] == (size, size)
          and img.shape[2] in (3, 4), str(img.shape))
    rgb = img[..., :3].astype(float)
    var = float(rgb.var())
    check(f"{name}: not blank (variance {var:.4f})", var > 0.005)
    # background = most common colour
    flat = (rgb.reshape(-1, 3) * 255).round().astype(int)
    keys = flat[:, 0] * 65536 + flat[:, 1] * 256 + flat[:, 2]
    vals, counts = np.unique(keys, return_counts=True)
    bg = vals[np.argmax(counts)]
    bg_rgb = np.array([bg // 65536, (bg // 256) % 256, bg % 256]) / 255.0
    diff = np.abs(rgb - bg_rgb).max(axis=2)
    frac = float((diff > 0.1).mean())
    check(f"{name}: non-background fraction {frac:.3f}", 0.03 < frac < 0.95)
    return rgb


def main():
    t_all = time.perf_counter()
    with tempfile.TemporaryDirectory(prefix="test_plot_sample-") as tmp:
        sample = os.path.join(tmp, "sample.json")
        make_sample(sample)

        # 1. explicit output and size, colour by fibre
        out = os.path.join(tmp, "out", "fibres.png")
        p, dt = run(sample, "-o", out, "--size", "400", "--title", "test sample")
        check(f"render --size 400 exits 0 ({dt:.1f} s)", p.returncode == 0,
              p.stderr.strip()[-500:])
        rgb = check_png("size 400", out, 400)
        if rgb is not None:
            chroma = rgb.max(axis=2) - rgb.min(axis=2)
            cfrac = float((chroma > 0.15).mean())
            check(f"size 400: coloured (tube) pixel fraction {cfrac:.3f}", cfrac > 0.02)
        leftovers = [f for f in os.listdir(os.path.dirname(out)) if f != "fibres.png"]
        check("no temporary files left next to the PNG", not leftovers, str(leftovers))

        # 2. default output path: SAMPLE's folder / sample.png
        p, dt = run(sample, "--size", "300", "--colour-by", "height", "--view", "35", "30")
        check(f"default output, --colour-by height, --view exits 0 ({dt:.1f} s)",
              p.returncode == 0, p.stderr.strip()[-500:])
        check_png("default output", os.path.join(tmp, "sample.png"), 300)

        # 3. single colour, no title, overwriting an existing file
        out3 = os.path.join(tmp, "plain.png")
        with open(out3, "wb") as f:
            f.write(b"old")
        p, dt = run(sample, "-o", out3, "--size", "256", "--colour-by", "none", "--title", "")
        check(f"--colour-by none exits 0 ({dt:.1f} s)", p.returncode == 0,
              p.stderr.strip()[-500:])
        check_png("colour none", out3, 256)

        # 4. missing file
        missing = os.path.join(tmp, "does-not-exist.json")
        p, _ = run(missing, "-o", os.path.join(tmp, "x.png"))
        lines = [ln for ln in p.stderr.splitlines() if ln.strip()]
        check("missing file exits 2", p.returncode == 2, f"rc={p.returncode}")
        check("missing file: one stderr line naming the file",
              len(lines) == 1 and "does-not-exist.json" in lines[0], repr(p.stderr))
        check("missing file: no PNG written", not os.path.exists(os.path.join(tmp, "x.png")))

        # 5. malformed JSON
        bad = os.path.join(tmp, "broken.json")
        with open(bad, "w") as f:
            f.write('{"format": "entangle-sample", "box": [1, 1, 1], "fibres": [')
        p, _ = run(bad, "-o", os.path.join(tmp, "y.png"))
        lines = [ln for ln in p.stderr.splitlines() if ln.strip()]
        check("malformed JSON exits 2", p.returncode == 2, f"rc={p.returncode}")
        check("malformed JSON: one stderr line naming the file",
              len(lines) == 1 and "broken.json" in lines[0], repr(p.stderr))

        # 6. valid JSON, invalid sample (bad box, bad points)
        for label, payload in (
                ("no box", {"format": "entangle-sample", "fibres": []}),
                ("bad points", {"format": "entangle-sample", "box": [1, 1, 1],
                                "fibres": [{"id": 0, "radius": 0.01,
                                            "points": [[0, 0], [1, 1]]}]})):
            path = os.path.join(tmp, "invalid.json")
            with open(path, "w") as f:
                json.dump(payload, f)
            p, _ = run(path, "-o", os.path.join(tmp, "z.png"))
            lines = [ln for ln in p.stderr.splitlines() if ln.strip()]
            check(f"invalid sample ({label}) exits 2 with one line",
                  p.returncode == 2 and len(lines) == 1 and "invalid.json" in lines[0],
                  f"rc={p.returncode} stderr={p.stderr!r}")

    elapsed = time.perf_counter() - t_all
    check(f"total runtime {elapsed:.1f} s under 30 s", elapsed < 30.0)
    print(f"{passed} passed, {failed} failed")
    return 0 if failed == 0 else 1


if __name__ == "__main__":
    sys.exit(main())
