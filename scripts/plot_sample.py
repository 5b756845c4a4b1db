#!/usr/bin/env python3
"""Render a periodic fibre sample (entangle-sample JSON) as shaded 3D tubes.

Usage:
  python3 scripts/plot_sample.py SAMPLE.json [-o OUT.png] [--size 1200]
      [--view ELEV AZIM] [--colour-by fibre|height|none] [--title TEXT]

Each fibre is drawn as a closed tube of its radius around its polyline
(rotation-minimizing frame, Lambert + a little specular shading computed
from the face normals), all tubes in one depth-sorted Poly3DCollection, the
periodic box as a thin wireframe.  Large samples are reduced (fewer
vertices around the tube, subsampled points) to stay fast; what was reduced
is printed.  The PNG is written atomically (temporary file + os.replace).

Exit status: 0 on success, 2 for a missing or invalid input file (one line
on stderr), 1 for an unexpected failure while rendering or writing.
"""

import argparse
import json
import math
import os
import sys
import tempfile
import time

import numpy as np
import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
from matplotlib import colors as mcolors  # noqa: E402
from mpl_toolkits.mplot3d.art3d import Poly3DCollection  # noqa: E402

# Rendering budget: above this many tube faces the mesh is reduced.
FACE_BUDGET = 300_000
# Above this many fibres the tubes are thin on screen: fewer sides suffice.
MANY_FIBRES = 300
# Vertices around a tube at full detail (even: the end caps are split into
# quads; reduced meshes use 10, 8 or 6).
SIDES_FULL = 12
# Never subsample a fibre below this many points.
MIN_POINTS = 4


class SampleError(Exception):
    """The input file is missing or not a valid entangle sample."""


# --------------------------------------------------------------------------
# Input
# --------------------------------------------------------------------------

def _finite_number(v):
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)


def load_sample(path):
    """Read and validate SAMPLE.json; returns (box, seed, fibres).

    fibres: list of dicts {"id": int, "radius": float, "points": (n,3) array}.
    Raises SampleError with a one-line message on any problem.
    """
    if not os.path.exists(path):
        raise SampleError(f"{path}: no such file")
    if os.path.isdir(path):
        raise SampleError(f"{path}: is a folder, expected a sample JSON file")
    try:
        with open(path, "r", encoding="utf-8") as f:
            data = json.load(f)
    except json.JSONDecodeError as e:
        raise SampleError(f"{path}: not valid JSON ({e.msg} at line {e.lineno} column {e.colno})")
    except UnicodeDecodeError:
        raise SampleError(f"{path}: not valid JSON (not UTF-8 text)")
    except OSError as e:
        raise SampleError(f"{path}: cannot read ({e.strerror})")

    if not isinstance(data, dict):
        raise SampleError(f"{path}: top level is not a JSON object")
    fmt = data.get("format")
    if fmt is not None and fmt != "entangle-sample":
        raise SampleError(f"{path}: format is {fmt!r}, expected 'entangle-sample'")
    version = data.get("format_version")
    if version is not None and version != 1:
        raise SampleError(f"{path}: format_version {version!r} is not supported (expected 1)")

    box = data.get("box")
    if (not isinstance(box, list) or len(box) != 3
            or not all(_finite_number(v) and v > 0 for v in box)):
        raise SampleError(f"{path}: 'box' must be a list of three positive numbers [Lx, Ly, Lz]")
    box = np.array(box, dtype=float)

    raw = data.get("fibres")
    if not isinstance(raw, list):
        raise SampleError(f"{path}: 'fibres' is missing or not a list")

    fibres = []
    for k, fb in enumerate(raw):
        where = f"{path}: fibre {k}"
        if not isinstance(fb, dict):
            raise SampleError(f"{where} is not an object")
        fid = fb.get("id", k)
        if not isinstance(fid, int) or isinstance(fid, bool):
            raise SampleError(f"{where}: 'id' is not an integer")
        where = f"{path}: fibre {k} (id {fid})"
        radius = fb.get("radius")
        if not _finite_number(radius) or radius <= 0:
            raise SampleError(f"{where}: 'radius' is missing or not a positive number")
        pts = fb.get("points")
        if not isinstance(pts, list) or len(pts) < 2:
            raise SampleError(f"{where}: 'points' must be a list of at least two [x, y, z]")
        try:
            arr = np.array(pts, dtype=float)
        except (ValueError, TypeError):
            raise SampleError(f"{where}: 'points' must be a list of [x, y, z] numbers")
        if arr.ndim != 2 or arr.shape[1] != 3:
            raise SampleError(f"{where}: 'points' must be a list of [x, y, z] numbers")
        if not np.all(np.isfinite(arr)):
            raise SampleError(f"{where}: 'points' contains a non-finite value")
        fibres.append({"id": fid, "radius": float(radius), "points": arr})

    seed = data.get("seed")
    return box, seed, fibres


def split_periodic_jumps(points, box):
    """Split a polyline where consecutive points jump by more than half the
    box (a periodic wrap): returns a list of pieces with >= 2 points."""
    d = np.abs(np.diff(points, axis=0))
    jump = np.any(d > 0.5 * box, axis=1)
    if not np.any(jump):
        return [points]
    cuts = np.nonzero(jump)[0] + 1
    return [p for p in np.split(points, cuts) if len(p) >= 2]


def drop_duplicate_points(points, eps):
    """Remove consecutive (near) duplicate points, which break the frame."""
    if len(points) < 2:
        return points
    step = np.linalg.norm(np.diff(points, axis=0), axis=1)
    keep = np.concatenate(([True], step > eps))
    return points[keep]


def subsample(points, stride):
    if stride <= 1 or len(points) <= MIN_POINTS:
        return points
    idx = np.arange(0, len(points), stride)
    if idx[-1] != len(points) - 1:
        idx = np.append(idx, len(points) - 1)
    if len(idx) < MIN_POINTS:
        idx = np.unique(np.linspace(0, len(points) - 1, MIN_POINTS).round().astype(int))
    return points[idx]


def subsampled_length(m, stride):
    """Number of points subsample() keeps of m points (vectorized over m)."""
    m = np.asarray(m, dtype=int)
    if stride <= 1:
        return m
    k = -(-m // stride) + ((m - 1) % stride != 0)
    k = np.maximum(k, np.minimum(m, MIN_POINTS))
    return np.where(m <= MIN_POINTS, m, k)


def face_count(lengths, sides, stride):
    """Faces of the tube mesh: side quads plus two caps of (sides-2)/2 quads."""
    if len(lengths) == 0:
        return 0
    segs = int(np.sum(subsampled_length(lengths, stride) - 1))
    return segs * sides + len(lengths) * (sides - 2)


def choose_detail(lengths, n_fibres):
    """(sides, stride) for the mesh: full detail when it fits FACE_BUDGET,
    else fewer sides (not below 8 while point subsampling can still help),
    then subsampled points, and 6 sides as the last resort."""
    if n_fibres <= MANY_FIBRES and face_count(lengths, SIDES_FULL, 1) <= FACE_BUDGET:
        return SIDES_FULL, 1
    # many fibres: tubes are small on screen, 10 or 8 around is plenty
    for s in (10, 8):
        if face_count(lengths, s, 1) <= FACE_BUDGET:
            return s, 1
    for stride in range(2, 9):
        if face_count(lengths, 8, stride) <= FACE_BUDGET:
            return 8, stride
    for stride in range(1, 65):
        if face_count(lengths, 6, stride) <= FACE_BUDGET:
            return 6, stride
    return 6, 64


# --------------------------------------------------------------------------
# Tube mesh
# --------------------------------------------------------------------------

def _normalize(v, axis=-1):
    n = np.linalg.norm(v, axis=axis, keepdims=True)
    return v / np.where(n > 0, n, 1.0)


def rotation_minimizing_frames(P, n):
    """Double-reflection rotation-minimizing frames (Wang et al. 2008) for a
    batch of padded polylines.

    P: (F, N, 3) points, fibre f valid for indices < n[f] (the rest padded
    with its last point).  Returns tangents T and normals R, both (F, N, 3).
    """
    F, N, _ = P.shape
    rows = np.arange(F)
    last = n - 1
    # unit segment directions; the padded tail repeats the last segment
    D = _normalize(np.diff(P, axis=1))                       # (F, N-1, 3)
    D = np.where((np.arange(N - 1)[None, :] < last[:, None])[..., None],
                 D, D[rows, last - 1][:, None, :])
    # vertex tangents: bisector of the adjacent segments (one-sided at the
    # ends); at a hairpin the bisector vanishes, then take the next segment
    T = np.empty_like(P)
    T[:, 0] = D[:, 0]
    T[:, -1] = D[:, -1]
    if N > 2:
        bis = D[:, :-1] + D[:, 1:]
        small = np.einsum("ijk,ijk->ij", bis, bis) < 1e-6
        T[:, 1:-1] = np.where(small[..., None], D[:, 1:], bis)
    T[rows, last] = D[rows, last - 1]
    T = _normalize(T)
    # Padded region: copy the last tangent so that the recursion is a no-op.
    pad = np.arange(N)[None, :] >= n[:, None]
    T = np.where(pad[..., None], T[rows, last][:, None, :], T)

    # Initial normal: perpendicular to T0, built from the least aligned axis.
    t0 = T[:, 0]
    axis = np.eye(3)[np.argmin(np.abs(t0), axis=1)]
    r0 = _normalize(np.cross(t0, axis))

    R = np.empty_like(P)
    R[:, 0] = r0
    r = r0
    for i in range(N - 1):
        v1 = P[:, i + 1] - P[:, i]
        c1 = np.einsum("ij,ij->i", v1, v1)
        ok1 = c1 > 1e-30
        c1s = np.where(ok1, c1, 1.0)
        rL = r - (2.0 / c1s * np.einsum("ij,ij->i", v1, r))[:, None] * v1
        tL = T[:, i] - (2.0 / c1s * np.einsum("ij,ij->i", v1, T[:, i]))[:, None] * v1
        rL = np.where(ok1[:, None], rL, r)
        tL = np.where(ok1[:, None], tL, T[:, i])
        v2 = T[:, i + 1] - tL
        c2 = np.einsum("ij,ij->i", v2, v2)
        ok2 = c2 > 1e-30
        c2s = np.where(ok2, c2, 1.0)
        rn = rL - (2.0 / c2s * np.einsum("ij,ij->i", v2, rL))[:, None] * v2
        rn = np.where(ok2[:, None], rn, rL)
        # re-orthogonalize against the tangent to stop drift
        rn = rn - np.einsum("ij,ij->i", rn, T[:, i + 1])[:, None] * T[:, i + 1]
        rn = _normalize(rn)
        R[:, i + 1] = rn
        r = rn
    return T, R


def build_tubes(pieces, sides):
    """Quad mesh of all tubes.

    pieces: list of (points (n,3), radius, colour_key index).
    Returns verts (M,4,3), normals (M,3), owner (M,) index into pieces.
    """
    if not pieces:
        return np.zeros((0, 4, 3)), np.zeros((0, 3)), np.zeros(0, dtype=int)
    all_verts, all_normals, all_owner = [], [], []
    # Batch pieces of similar length together to limit padding waste.
    lengths = np.array([len(p[0]) for p in pieces])
    order = np.argsort(lengths, kind="stable")
    theta = 2.0 * np.pi * np.arange(sides) / sides
    cos_t, sin_t = np.cos(theta), np.sin(theta)
    thm = theta + np.pi / sides  # mid-angle of each quad
    cos_m, sin_m = np.cos(thm), np.sin(thm)
    batch = 2048
    for b0 in range(0, len(order), batch):
        sel = order[b0:b0 + batch]
        n = lengths[sel]
        N = int(n.max())
        F = len(sel)
        P = np.empty((F, N, 3))
        rad = np.empty(F)
        for k, idx in enumerate(sel):
            pts, radius, _ = pieces[idx]
            P[k, :len(pts)] = pts
            P[k, len(pts):] = pts[-1]
            rad[k] = radius
        T, Rn = rotation_minimizing_frames(P, n)
        B = np.cross(T, Rn)
        # ring directions (F, N, S, 3) at the vertex angles and mid angles
        dirs = (cos_t[None, None, :, None] * Rn[:, :, None, :]
                + sin_t[None, None, :, None] * B[:, :, None, :])
        mids = (cos_m[None, None, :, None] * Rn[:, :, None, :]
                + sin_m[None, None, :, None] * B[:, :, None, :])
        ring = P[:, :, None, :] + rad[:, None, None, None] * dirs
        j1 = (np.arange(sides) + 1) % sides
        # side quads between ring i and ring i+1
        q = np.stack([ring[:, :-1, :], ring[:, 1:, :],
                      ring[:, 1:, j1], ring[:, :-1, j1]], axis=3)  # (F,N-1,S,4,3)
        qn = _normalize(mids[:, :-1] + mids[:, 1:])                   # (F,N-1,S,3)
        valid = np.arange(N - 1)[None, :] < (n - 1)[:, None]          # (F,N-1)
        all_verts.append(q[valid].reshape(-1, 4, 3))
        all_normals.append(qn[valid].reshape(-1, 3))
        all_owner.append(np.repeat(sel, (n - 1) * sides))
        # end caps, split into (sides-2)/2 quads: (0, j, j+1, j+2)
        rows = np.arange(F)
        js = np.arange(1, sides - 1, 2)
        for ring_end, normal in ((ring[:, 0], -T[:, 0]),
                                 (ring[rows, n - 1], T[rows, n - 1])):
            cq = np.stack([np.repeat(ring_end[:, None, 0], len(js), axis=1),
                           ring_end[:, js], ring_end[:, js + 1], ring_end[:, js + 2]],
                          axis=2)  # (F, ncap, 4, 3)
            all_verts.append(cq.reshape(-1, 4, 3))
            all_normals.append(np.repeat(normal, len(js), axis=0))
            all_owner.append(np.repeat(sel, len(js)))
    return (np.concatenate(all_verts), np.concatenate(all_normals),
            np.concatenate(all_owner))


# --------------------------------------------------------------------------
# Shading and drawing
# --------------------------------------------------------------------------

def view_vectors(elev, azim):
    """Unit vectors (towards the eye, screen right, screen up) in data space."""
    e, a = np.radians(elev), np.radians(azim)
    eye = np.array([np.cos(e) * np.cos(a), np.cos(e) * np.sin(a), np.sin(e)])
    right = np.array([-np.sin(a), np.cos(a), 0.0])
    up = np.cross(eye, right)
    return eye, right, up


def shade(base_rgb, normals, eye, light):
    """Lambert (two-sided for robustness) + ambient + Blinn-Phong highlight."""
    nl = np.einsum("ij,j->i", normals, light)
    ne = np.einsum("ij,j->i", normals, eye)
    # faces pointing away from the eye are hidden behind the front ones
    # anyway; flip them so that caps seen from inside stay lit sensibly
    flip = ne < 0
    nl = np.where(flip, -nl, nl)
    diffuse = np.clip(nl, 0.0, 1.0)
    h = _normalize(light + eye)
    nh = np.abs(np.einsum("ij,j->i", normals, h))
    spec = np.where(nl > 0, nh ** 40, 0.0)
    ambient, kd, ks = 0.28, 0.78, 0.35
    rgb = base_rgb * (ambient + kd * diffuse)[:, None] + ks * spec[:, None]
    return np.clip(rgb, 0.0, 1.0)


def fibre_colours(ids, mean_z, box, mode):
    """Base RGB per piece; returns (rgb (k,3), scalar mappable or None)."""
    k = len(ids)
    if mode == "none":
        return np.tile(mcolors.to_rgb("#c8a878"), (k, 1)), None
    if mode == "height":
        cmap = plt.get_cmap("viridis")
        norm = mcolors.Normalize(0.0, box[2])
        rgb = cmap(norm(mean_z))[:, :3]
        sm = matplotlib.cm.ScalarMappable(norm=norm, cmap=cmap)
        return rgb, sm
    # qualitative palette by fibre id; tab20 re-ordered so that neighbouring
    # ids get different hues (its natural order pairs dark/light of one hue)
    tab = np.array(plt.get_cmap("tab20").colors)
    tab = np.concatenate([tab[0::2], tab[1::2]])
    return tab[np.asarray(ids, dtype=np.int64) % len(tab)], None


def box_edges(box):
    L = box
    corners = np.array([[i * L[0], j * L[1], k * L[2]]
                        for i in (0, 1) for j in (0, 1) for k in (0, 1)])
    edges = []
    for a in range(8):
        for b in range(a + 1, 8):
            diff = np.abs(corners[a] - corners[b]) > 0
            if diff.sum() == 1:
                edges.append((a, b))
    return corners, edges


def render(box, seed, fibres, out_path, size, elev, azim, colour_by, title, log):
    t_start = time.perf_counter()
    eps = 1e-9 * float(box.max())

    # ---- pieces (periodic wraps split, duplicates removed) ---------------
    outside = 0
    raw_pieces = []  # (points, radius, fibre index)
    for fi, fb in enumerate(fibres):
        pts = fb["points"]
        tol = 1e-6 * box
        if np.any(pts < -tol) or np.any(pts > box + tol):
            outside += 1
        for piece in split_periodic_jumps(pts, box):
            piece = drop_duplicate_points(piece, eps)
            if len(piece) >= 2:
                raw_pieces.append((piece, fb["radius"], fi))
    if outside:
        log(f"warning: {outside} fibre(s) have points outside the box")

    # ---- level of detail ---------------------------------------------------
    lengths = np.array([len(p[0]) for p in raw_pieces], dtype=int)
    n_segments = int(np.sum(lengths - 1)) if len(lengths) else 0
    sides, stride = choose_detail(lengths, len(fibres))
    full = face_count(lengths, SIDES_FULL, 1)
    if sides != SIDES_FULL or stride != 1:
        msg = f"reduced: {sides} vertices around each tube (full: {SIDES_FULL})"
        if stride > 1:
            msg += f", 1 point in {stride} kept (at least {MIN_POINTS} per fibre)"
        msg += (f"; {len(fibres)} fibres, {n_segments} segments:"
                f" {face_count(lengths, sides, stride)} faces instead of {full}")
        log(msg)
    pieces = [(subsample(p, stride), r, fi) for (p, r, fi) in raw_pieces]

    # ---- mesh + colours ------------------------------------------------------
    verts, normals, owner = build_tubes(pieces, sides)
    ids = [fibres[fi]["id"] for (_, _, fi) in pieces]
    mean_z = np.array([p.mean(axis=0)[2] for (p, _, _) in pieces]) if pieces else np.zeros(0)
    base, mappable = fibre_colours(ids, mean_z, box, colour_by)
    eye, right, up = view_vectors(elev, azim)
    light = _normalize(0.85 * eye + 0.55 * up - 0.45 * right)
    if len(verts):
        rgb = shade(base[owner], normals, eye, light)
        # mild depth cue: faces far from the eye a little darker
        reach = 0.5 * float(np.abs(box) @ np.abs(eye))
        depth = (verts.mean(axis=1) - box / 2.0) @ eye / max(reach, 1e-300)
        rgb = rgb * (0.86 + 0.14 * np.clip(depth, -1.0, 1.0))[:, None]
    else:
        rgb = np.zeros((0, 3))
    t_mesh = time.perf_counter()

    # ---- figure --------------------------------------------------------------
    dpi = 100.0
    fig = plt.figure(figsize=(size / dpi, size / dpi), dpi=dpi)
    fscale = min(2.5, max(0.8, size / 900.0))
    top = 0.94 if title else 0.99
    width = 0.86 if mappable is not None else 0.96
    ax = fig.add_axes([0.02, 0.01, width, top - 0.01], projection="3d")
    ax.computed_zorder = False
    ax.view_init(elev=elev, azim=azim)
    ax.set_xlim(0, box[0])
    ax.set_ylim(0, box[1])
    ax.set_zlim(0, box[2])
    # (set_box_aspect scales its argument in place: pass a copy)
    # labels take relatively more room in small images
    zoom = 0.9 - 0.08 * min(1.0, max(0.0, (900.0 - size) / 500.0))
    ax.set_box_aspect(box.copy(), zoom=zoom)
    for _name, axis, L in (("x", ax.xaxis, box[0]), ("y", ax.yaxis, box[1]),
                          ("z", ax.zaxis, box[2])):
        axis.set_ticks(np.linspace(0.0, L, 3))
        axis.set_major_formatter(matplotlib.ticker.FormatStrFormatter("%g"))
        axis.set_pane_color((0.95, 0.95, 0.96, 1.0))
        axis.pane.set_edgecolor((0.75, 0.75, 0.78, 1.0))
        axis.label.set_size(11 * fscale)
        axis._axinfo["grid"]["linewidth"] = 0.4 * fscale
        axis._axinfo["grid"]["color"] = (0.85, 0.85, 0.87, 1.0)
    ax.tick_params(labelsize=8.5 * fscale, pad=0.5 * fscale)
    ax.set_xlabel("x", labelpad=2 * fscale)
    ax.set_ylabel("y", labelpad=2 * fscale)
    ax.set_zlabel("z", labelpad=2 * fscale)

    # box: the three edges at the corner farthest from the eye are behind the
    # fibres, the rest in front of them
    corners, edges = box_edges(box)
    centre = box / 2.0
    far = int(np.argmin((corners - centre) @ eye))
    lw = 0.7 * fscale
    for a, b in edges:
        back = far in (a, b)
        seg = corners[[a, b]]
        ax.plot(seg[:, 0], seg[:, 1], seg[:, 2],
                color=(0.25, 0.25, 0.3), lw=lw, alpha=0.9 if back else 0.6,
                zorder=0 if back else 3, solid_capstyle="round")

    if len(verts):
        coll = Poly3DCollection(verts, zsort="average")
        rgba = np.concatenate([rgb, np.ones((len(rgb), 1))], axis=1)
        coll.set_facecolor(rgba)
        # edges in the face colour hide the anti-aliasing seams between quads
        coll.set_edgecolor(rgba)
        coll.set_linewidth(0.25 * fscale * 0.5 if len(verts) > 50_000 else 0.3 * fscale)
        coll.set_zorder(1)
        ax.add_collection3d(coll)

    if mappable is not None:
        cax = fig.add_axes([0.89, 0.3, 0.02, 0.4])
        cb = fig.colorbar(mappable, cax=cax)
        cb.set_label("mean z of fibre", size=10 * fscale)
        cb.ax.tick_params(labelsize=8 * fscale)

    if title:
        fig.suptitle(title, y=0.985, fontsize=13 * fscale)

    # ---- write atomically -----------------------------------------------------
    out_dir = os.path.dirname(os.path.abspath(out_path))
    os.makedirs(out_dir, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=".plot_sample-", suffix=".png", dir=out_dir)
    try:
        with os.fdopen(fd, "wb") as fh:
            fig.savefig(fh, format="png", dpi=dpi)
        os.replace(tmp, out_path)
    except BaseException:
        try:
            os.unlink(tmp)
        except OSError:
            pass
        raise
    finally:
        plt.close(fig)
    t_end = time.perf_counter()
    log(f"wrote {out_path} ({size}x{size}, {len(fibres)} fibres, {len(verts)} faces;"
        f" mesh {t_mesh - t_start:.1f} s, draw {t_end - t_mesh:.1f} s)")


def default_title(path, box, seed, fibres):
    dims = "\u00d7".join(f"{v:g}" for v in box)
    s = f"{len(fibres)} fibres, box {dims}"
    if seed is not None:
        s += f", seed {seed}"
    return s


def parse_args(argv):
    p = argparse.ArgumentParser(
        description="Render an entangle sample JSON as shaded 3D tubes to a PNG.")
    p.add_argument("sample", help="sample JSON written by entangle")
    p.add_argument("-o", "--output", help="output PNG (default: SAMPLE's folder/sample.png)")
    p.add_argument("--size", type=int, default=1200, help="image width and height in pixels")
    p.add_argument("--view", nargs=2, type=float, metavar=("ELEV", "AZIM"),
                   default=(22.0, -58.0), help="camera elevation and azimuth in degrees")
    p.add_argument("--colour-by", "--color-by", dest="colour_by",
                   choices=("fibre", "height", "none"), default="fibre")
    p.add_argument("--title", default=None,
                   help="figure title (default: fibre count, box and seed; '' for none)")
    args = p.parse_args(argv)
    if not 64 <= args.size <= 10000:
        p.error("--size must be between 64 and 10000 pixels")
    return args


def main(argv=None):
    args = parse_args(sys.argv[1:] if argv is None else argv)
    try:
        box, seed, fibres = load_sample(args.sample)
    except SampleError as e:
        print(f"plot_sample: error: {e}", file=sys.stderr)
        return 2
    out = args.output or os.path.join(os.path.dirname(os.path.abspath(args.sample)), "sample.png")
    title = args.title if args.title is not None else default_title(args.sample, box, seed, fibres)
    if not fibres:
        print("plot_sample: warning: the sample has no fibres; drawing the box only")
    try:
        render(box, seed, fibres, out, args.size, args.view[0], args.view[1],
               args.colour_by, title, lambda m: print(f"plot_sample: {m}"))
    except OSError as e:
        print(f"plot_sample: error: cannot write {out}: {e.strerror or e}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
