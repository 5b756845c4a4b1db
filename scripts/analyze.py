#!/usr/bin/env python3
"""Analysis of compression runs: the power laws of the seed's section 6.

Usage:
  python3 scripts/analyze.py OUTDIR [-o REPORTDIR] [--onset 0.01]
      [--from-strain EPS] [--split 0.85] [--baudequin-from 0.5]
      [--min-points 5] [--no-configurations] [-q]

OUTDIR is either one run folder (it holds history.csv and case.resolved.yaml,
as written by `entangle run CASE.yaml -o OUTDIR`) or a study folder: one with
a study.json manifest (docs/outputs.md, "Study folders") or, without one, any
folder below which run folders are found.  The runs are grouped by crimp (the
bending-angle interval of the sample, `sample.bending_angle_deg`) and each
group and the whole ensemble are summarised across seeds.

Written to REPORTDIR (default OUTDIR/analysis): fits.json (every fit, per
sample, per crimp and for the ensemble; schema in docs/outputs.md), the
figures loading_curves.png, power_law.png, van_wyk.png, baudequin.png,
contacts.png, configurations.png, and report.md with report.html (the same
report, figures inline).

Fits (all by least squares on the logarithms; the ranges are in strain, the
nominal compressive strain eps = 1 - H / H0):
  power_law_low   F = A x^n, x = (phi - phi0) / phi0, over [eps_on, split]
  power_law_high  the same over [split, end of run]
  van_wyk         F = K (phi^3 - phi0^3)^n over [eps_on, split] (van Wyk: n = 1)
  baudequin_fixed F = B (eps* - eps)^(-3/2) over [baudequin-from, end]: B, eps*
  baudequin_free  F = B (eps* - eps)^(-p) over the same range: B, eps*, p
  contacts_elements, contacts_zones
                  n = C phi^m over [eps_on,n, end] (active contact elements,
                  contact zones)
  contacts_elements_high, contacts_zones_high
                  the same over [contacts-split, end] (default 0.5: phi at
                  least 2 phi0), once the contact network is formed
eps_on (the load fits' lower bound) is the first strain at which the load
reaches --onset times its largest value up to `split` (or --from-strain);
eps_on,n is the first strain at which the count reaches --onset times its
largest value (and at least 1).  Points with a non-positive value are left
out of the log fits and counted.  A fit without enough points is null, with
its reason.

Exit status: 0 done; 2 the folder is not a run or a study, or no run in it can
be read (one line on stderr); 1 an unexpected failure.
"""

import argparse
import base64
import csv
import datetime
import html
import json
import math
import os
import platform
import struct
import sys
import tempfile
import time
import xml.etree.ElementTree as ET

import numpy as np
import scipy
from scipy import optimize

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

HERE = os.path.dirname(os.path.abspath(__file__))
if HERE not in sys.path:
    sys.path.insert(0, HERE)
import plot_sample  # noqa: E402  (tube mesh and shading for the configurations)

FORMAT = "entangle-analysis"
FORMAT_VERSION = 1
STUDY_FORMAT = "entangle-study"

# Pixel sizes of the figures (width, height); configurations.png depends on
# the number of samples: see configurations_size().
PLOT_SIZE = (1000, 700)
WIDE_PLOT_SIZE = (1400, 600)
PANEL_PX = 320
# configurations.png: at most this many samples (two panels each) per row.
CONFIG_SAMPLES_PER_ROW = 3
CONFIG_HEADER_PX = 60
DPI = 100

# The seed's values (Durville 2005, section 6).
PAPER = {
    "power_law_low": {"exponent": 1.5, "text": "3/2 up to 85% compression (eq. 19)"},
    "power_law_high": {"exponent": 5.0, "text": "rising to about 5 beyond 85%"},
    "van_wyk": {"exponent": 1.0,
                "text": "F proportional to phi^3 - phi0^3 (van Wyk; better with higher crimp)"},
    "baudequin_fixed": {"eps_star": 0.96, "exponent": -1.5,
                        "text": "F proportional to (eps* - eps)^(-3/2), eps* about 0.96 (eq. 20)"},
    "baudequin_free": {"eps_star": 0.96, "exponent": -1.5,
                       "text": "as baudequin_fixed, exponent left free"},
    "contacts_elements": {"exponent": 2.0 / 3.0,
                          "text": "n_ct proportional to phi^(2/3) (eq. 21)"},
    "contacts_zones": {"exponent": 2.0 / 3.0,
                       "text": "n_ct proportional to phi^(2/3) (eq. 21), counted by zones"},
    "contacts_elements_high": {"exponent": 2.0 / 3.0,
                               "text": "n_ct proportional to phi^(2/3) (eq. 21; the paper "
                                       "states no range)"},
    "contacts_zones_high": {"exponent": 2.0 / 3.0,
                            "text": "n_ct proportional to phi^(2/3) (eq. 21), by zones"},
}
FIT_KEYS = ("power_law_low", "power_law_high", "van_wyk", "baudequin_fixed",
            "baudequin_free", "contacts_elements", "contacts_zones", "contacts_elements_high",
            "contacts_zones_high")
LAWS = {
    "power_law_low": "F = A ((phi - phi0)/phi0)^n",
    "power_law_high": "F = A ((phi - phi0)/phi0)^n",
    "van_wyk": "F = K (phi^3 - phi0^3)^n",
    "baudequin_fixed": "F = B (eps* - eps)^(-3/2)",
    "baudequin_free": "F = B (eps* - eps)^(-p)",
    "contacts_elements": "n_elements = C phi^m",
    "contacts_zones": "n_zones = C phi^m",
    "contacts_elements_high": "n_elements = C phi^m",
    "contacts_zones_high": "n_zones = C phi^m",
}
# The count columns of history.csv behind the contact fits.
CONTACT_COLUMNS = {"contacts_elements": "active_contacts", "contacts_zones": "contact_zones",
                   "contacts_elements_high": "active_contacts",
                   "contacts_zones_high": "contact_zones"}
REQUIRED_COLUMNS = ("strain", "volume_fraction", "force")
# Search interval of eps* beyond the last strain fitted.
EPS_STAR_MAX = 5.0


class AnalysisError(Exception):
    """The input is not a run or a study folder, or cannot be read."""


# --------------------------------------------------------------------------
# Reading
# --------------------------------------------------------------------------

def _scalar(text):
    """A YAML plain or quoted scalar as int, float, bool, None or str."""
    t = text.strip()
    if len(t) >= 2 and t[0] == t[-1] and t[0] in "'\"":
        return t[1:-1]
    low = t.lower()
    if low in ("true", "false"):
        return low == "true"
    if low in ("null", "~", ""):
        return None
    try:
        return int(t)
    except ValueError:
        pass
    try:
        return float(t)
    except ValueError:
        return t


def _flow_value(text):
    """A scalar or a flow sequence of scalars ([a, b, c]); other flow
    collections are returned as text."""
    t = text.strip()
    if t.startswith("[") and t.endswith("]"):
        inner = t[1:-1].strip()
        if not inner:
            return []
        if "[" in inner or "{" in inner:
            return t
        return [_scalar(v) for v in inner.split(",")]
    return _scalar(t)


def read_case(path):
    """The two-level mappings of a case.resolved.yaml (as yaml-cpp writes
    it): {section: {key: value}}, values scalars or flow lists of scalars.
    Deeper structure (fibre lists, boundary entries) is skipped; it is not
    needed here.  Raises AnalysisError if the file cannot be read."""
    try:
        with open(path, "r", encoding="utf-8") as f:
            lines = f.read().splitlines()
    except (OSError, UnicodeDecodeError) as e:
        raise AnalysisError(f"{path}: cannot read ({e})")
    out = {}
    section = None
    sub_indent = None
    for raw in lines:
        if not raw.strip() or raw.lstrip().startswith("#"):
            continue
        indent = len(raw) - len(raw.lstrip(" "))
        line = raw.strip()
        if indent == 0:
            sub_indent = None
            if ":" not in line:
                section = None
                continue
            key, _, rest = line.partition(":")
            key = key.strip()
            if rest.strip():
                out[key] = _flow_value(rest)
                section = None
            else:
                out[key] = {}
                section = key
            continue
        if section is None or not isinstance(out.get(section), dict):
            continue
        if sub_indent is None:
            sub_indent = indent
        if indent != sub_indent or line.startswith("- ") or ":" not in line:
            continue
        key, _, rest = line.partition(":")
        if rest.strip():
            out[section][key.strip()] = _flow_value(rest)
    return out


def read_history(path):
    """history.csv as {column: float array}; raises AnalysisError if it is
    unreadable, empty or lacks a required column."""
    try:
        with open(path, "r", encoding="utf-8", newline="") as f:
            rows = list(csv.reader(f))
    except (OSError, UnicodeDecodeError) as e:
        raise AnalysisError(f"{path}: cannot read ({e})")
    if not rows:
        raise AnalysisError(f"{path}: empty file")
    header = [h.strip() for h in rows[0]]
    missing = [c for c in REQUIRED_COLUMNS if c not in header]
    if missing:
        raise AnalysisError(f"{path}: no column {', '.join(missing)} (not a compression run?)")
    data = [r for r in rows[1:] if r]
    cols = {}
    for j, name in enumerate(header):
        vals = np.full(len(data), np.nan)
        for i, r in enumerate(data):
            if j < len(r):
                try:
                    vals[i] = float(r[j])
                except ValueError:
                    pass
        cols[name] = vals
    if len(data) == 0:
        raise AnalysisError(f"{path}: no increments (header only)")
    return cols


def read_json(path):
    """A JSON file, or None if it is absent or unreadable."""
    try:
        with open(path, "r", encoding="utf-8") as f:
            return json.load(f)
    except (OSError, ValueError):
        return None


def read_nodes(path):
    """nodes.csv as {fibre: (n,3) array ordered by node}, or None."""
    try:
        with open(path, "r", encoding="utf-8", newline="") as f:
            reader = csv.DictReader(f)
            fibres = {}
            for r in reader:
                fibres.setdefault(int(r["fibre"]), []).append(
                    (int(r["node"]), float(r["x"]), float(r["y"]), float(r["z"])))
    except (OSError, ValueError, KeyError, TypeError):
        return None
    out = {}
    for k, rows in fibres.items():
        rows.sort()
        out[k] = np.array([r[1:] for r in rows])
    return out or None


def read_last_vtp(folder):
    """The fibres of the last vtk/fibres_NNNNNN.vtp (ASCII VTK PolyData) as
    {fibre: (n,3) array}, or None."""
    vtk = os.path.join(folder, "vtk")
    try:
        names = sorted(n for n in os.listdir(vtk)
                       if n.startswith("fibres_") and n.endswith(".vtp"))
    except OSError:
        return None
    if not names:
        return None
    try:
        root = ET.parse(os.path.join(vtk, names[-1])).getroot()
        piece = root.find("PolyData/Piece")
        pts = np.array(piece.find("Points/DataArray").text.split(), dtype=float).reshape(-1, 3)
        arrays = {a.get("Name"): a for a in piece.find("Lines").findall("DataArray")}
        conn = np.array(arrays["connectivity"].text.split(), dtype=int)
        offs = np.array(arrays["offsets"].text.split(), dtype=int)
    except (ET.ParseError, AttributeError, KeyError, ValueError, OSError):
        return None
    out = {}
    start = 0
    for k, end in enumerate(offs):
        out[k] = pts[conn[start:end]]
        start = end
    return out


def is_run_folder(path):
    return (os.path.isfile(os.path.join(path, "history.csv"))
            and os.path.isfile(os.path.join(path, "case.resolved.yaml")))


class Run:
    """One compression run: its history, case and what the analysis needs."""

    def __init__(self, path, name, manifest_entry=None):
        self.path = path
        self.name = name
        self.notes = []
        self.history = read_history(os.path.join(path, "history.csv"))
        self.case = read_case(os.path.join(path, "case.resolved.yaml"))
        self.metadata = read_json(os.path.join(path, "metadata.json")) or {}
        self.sample = read_json(os.path.join(path, "sample.json"))
        self.stats = read_json(os.path.join(path, "sample_stats.json"))
        sample_case = self.case.get("sample") if isinstance(self.case.get("sample"), dict) else {}
        sample_params = (self.sample or {}).get("parameters") or {}
        bend = sample_case.get("bending_angle_deg", sample_params.get("bending_angle_deg"))
        if isinstance(bend, list) and len(bend) == 2 and all(
                isinstance(v, (int, float)) for v in bend):
            self.bending = [float(bend[0]), float(bend[1])]
        else:
            self.bending = None
            self.notes.append("no sample.bending_angle_deg in case.resolved.yaml or "
                              "sample.json: crimp unknown")
        seed = sample_case.get("seed", (self.sample or {}).get("seed", self.metadata.get("seed")))
        self.seed = seed if isinstance(seed, int) else None
        comp = self.case.get("compression")
        comp = comp if isinstance(comp, dict) else {}
        self.strain_target = comp.get("strain") if isinstance(comp.get("strain"), (int, float)) \
            else None
        self.axis = comp.get("axis", "z") if comp.get("axis") in ("x", "y", "z") else "z"
        if manifest_entry:
            mc = manifest_entry.get("crimp_deg", manifest_entry.get("bending_angle_deg"))
            if self.bending is not None and mc is not None:
                mc_max = mc[1] if isinstance(mc, list) else mc
                if not math.isclose(float(mc_max), self.bending[1]):
                    self.notes.append(f"study.json gives crimp {mc}, the case "
                                      f"{self.bending}: the case is used")
            ms = manifest_entry.get("seed")
            if ms is not None and self.seed is not None and ms != self.seed:
                self.notes.append(f"study.json gives seed {ms}, the case {self.seed}: "
                                  "the case is used")

        h = self.history
        order = np.argsort(h["strain"], kind="stable")
        if np.any(np.diff(h["strain"]) < 0):
            self.notes.append("history.csv strains not increasing: sorted")
            self.history = h = {k: v[order] for k, v in h.items()}
        ok = np.isfinite(h["strain"]) & np.isfinite(h["volume_fraction"]) & np.isfinite(h["force"])
        if not np.all(ok):
            self.notes.append(f"{int((~ok).sum())} row(s) with unreadable numbers dropped")
            self.history = h = {k: v[ok] for k, v in h.items()}
        if len(h["strain"]) == 0:
            raise AnalysisError(f"{path}/history.csv: no readable increment")
        self.strain = h["strain"]
        self.phi = h["volume_fraction"]
        self.force = h["force"]
        # nominal phi = phi0 H0 / H = phi0 / (1 - eps): phi0 from every row
        self.phi0 = float(np.median(self.phi * (1.0 - self.strain)))
        self.x = (self.phi - self.phi0) / self.phi0
        self.strain_end = float(self.strain.max())
        status = self.metadata.get("exit_status")
        self.complete = (status == 0 and (self.strain_target is None
                                          or self.strain_end >= self.strain_target - 1e-9))
        if status is None:
            self.notes.append("no metadata.json (run in progress or killed?)")
        elif status != 0:
            self.notes.append(f"the run stopped (exit status {status}): "
                              f"{self.metadata.get('message', '')}".strip())
        if self.strain_target is not None and self.strain_end < self.strain_target - 1e-9:
            self.notes.append(f"reached strain {self.strain_end:.4g} of {self.strain_target:.4g}")

    @property
    def crimp_label(self):
        if self.bending is None:
            return "unknown"
        lo, hi = self.bending
        return f"{hi:g} deg" if lo == 0 else f"{lo:g}-{hi:g} deg"

    @property
    def crimp_key(self):
        return (-1.0, -1.0) if self.bending is None else tuple(self.bending)

    def column(self, name):
        return self.history.get(name)


def discover(outdir):
    """The runs of OUTDIR: ('run', [Run]) or ('study', [Run], skipped,
    manifest).  Raises AnalysisError if there is none."""
    outdir = os.path.abspath(outdir)
    if not os.path.exists(outdir):
        raise AnalysisError(f"{outdir}: no such folder")
    if not os.path.isdir(outdir):
        raise AnalysisError(f"{outdir}: not a folder (expected a run or a study folder)")
    if is_run_folder(outdir):
        return "run", [Run(outdir, os.path.basename(outdir.rstrip("/")) or outdir)], [], None
    skipped = []
    entries = []  # (path, name, manifest entry)
    manifest_path = os.path.join(outdir, "study.json")
    manifest = None
    if os.path.isfile(manifest_path):
        manifest = read_json(manifest_path)
        if not isinstance(manifest, dict) or not isinstance(manifest.get("samples"), list):
            raise AnalysisError(f"{manifest_path}: not a study manifest (no 'samples' list)")
        if manifest.get("format") not in (None, STUDY_FORMAT):
            raise AnalysisError(f"{manifest_path}: format is {manifest.get('format')!r}, "
                                f"expected {STUDY_FORMAT!r}")
        for k, s in enumerate(manifest["samples"]):
            if not isinstance(s, dict) or not isinstance(s.get("path"), str):
                skipped.append({"path": None, "reason": f"study.json samples[{k}]: no 'path'"})
                continue
            p = os.path.normpath(os.path.join(outdir, s["path"]))
            name = s.get("name") if isinstance(s.get("name"), str) else s["path"]
            if not is_run_folder(p):
                skipped.append({"path": p, "name": name,
                                "reason": "no history.csv and case.resolved.yaml (not run yet?)"})
                continue
            entries.append((p, name, s))
    else:
        for root, dirs, files in os.walk(outdir):
            dirs.sort()
            if "history.csv" in files and "case.resolved.yaml" in files:
                entries.append((root, os.path.relpath(root, outdir), None))
                dirs[:] = []  # a run folder holds no runs
    runs = []
    for p, name, entry in entries:
        try:
            runs.append(Run(p, name, entry))
        except AnalysisError as e:
            skipped.append({"path": p, "name": name, "reason": str(e)})
    if not runs:
        if not entries and not skipped:
            raise AnalysisError(f"{outdir}: not a run folder (no history.csv and "
                                "case.resolved.yaml) and no run folder below it")
        reasons = "; ".join(s["reason"] for s in skipped) or "none found"
        raise AnalysisError(f"{outdir}: no readable run ({reasons})")
    # shorter names when the basenames are unique
    if manifest is None:
        bases = [os.path.basename(r.path) for r in runs]
        if len(set(bases)) == len(bases):
            for r, b in zip(runs, bases):
                r.name = b
    return "study", runs, skipped, manifest


# --------------------------------------------------------------------------
# Fits
# --------------------------------------------------------------------------

def _exp(v):
    """exp(v), or None where it overflows (a prefactor out of range)."""
    try:
        return math.exp(v)
    except OverflowError:
        return None


def _times(a, b):
    return a * b if a is not None and b is not None else None


def _null_fit(key, reason, **extra):
    fit = {"law": LAWS[key], "exponent": None, "exponent_stderr": None, "prefactor": None,
           "range": None, "points": 0, "reason": reason}
    fit.update(extra)
    return fit


def _agreement(value, stderr, ref, what="exponent"):
    """A sentence comparing a measured value with the paper's."""
    if value is None:
        return "no fit"
    if stderr is None or not np.isfinite(stderr) or stderr <= 0:
        return f"{what} {value:.3g} against {ref:.3g}: no uncertainty to judge by"
    d = (value - ref) / stderr
    if abs(d) <= 2.0:
        return f"agrees with {ref:.3g} within 2 stderr ({d:+.1f} stderr)"
    return f"differs from {ref:.3g} by {d:+.1f} stderr"


def _loglog_core(key, X, Y, groups, ref_exponent):
    """Least squares of Y = a_g + n X (one intercept per group, one slope):
    the fit's numbers, or None if X has no spread within the groups."""
    m = int(groups.max()) + 1
    count = np.bincount(groups, minlength=m).astype(float)
    xm = np.bincount(groups, X, minlength=m) / count
    ym = np.bincount(groups, Y, minlength=m) / count
    Xc = X - xm[groups]
    Yc = Y - ym[groups]
    sxx = float(Xc @ Xc)
    if sxx <= 1e-300:
        return None
    n = len(X)
    slope = float(Xc @ Yc / sxx)
    icpt = ym - slope * xm
    res = Yc - slope * Xc
    ssr = float(res @ res)
    sst = float(np.sum((Y - Y.mean()) ** 2))
    dof = n - m - 1
    s2 = ssr / dof if dof > 0 else None
    se_slope = math.sqrt(s2 / sxx) if s2 is not None else None
    se_icpt = (math.sqrt(s2 * (1.0 / n + xm[0] ** 2 / sxx))
               if s2 is not None and m == 1 else None)
    fit = {
        "law": LAWS[key],
        "exponent": slope,
        "exponent_stderr": se_slope,
        "prefactor": _exp(float(icpt.mean())),
        "prefactor_stderr": _times(_exp(float(icpt[0])), se_icpt) if m == 1 else None,
        "points": n,
        "r2_log": 1.0 - ssr / sst if sst > 0 else None,
        "rms_log_residual": math.sqrt(ssr / n),
        "reason": None,
    }
    if m > 1:
        fit["prefactors"] = [_exp(float(a)) for a in icpt]
    if ref_exponent is not None:
        la = np.bincount(groups, Y - ref_exponent * X, minlength=m) / count
        r = Y - ref_exponent * X - la[groups]
        fit["reference"] = {
            "exponent": ref_exponent, "prefactor": _exp(float(la.mean())),
            "rms_log_residual": math.sqrt(float(r @ r) / n)}
        fit["agreement"] = _agreement(slope, se_slope, ref_exponent)
    return fit


def loglog_fit(key, xv, yv, strain, lo, hi, min_points, x_name, y_name, ref_exponent,
               requested=None, notes=None):
    """Least squares of log y = log A + n log x over the rows with strain in
    [lo, hi]; rows with x <= 0 or y <= 0 are left out and counted.  Returns
    (fit dict, (log x, log y) used) or (null fit, None)."""
    notes = list(notes or [])
    req = [float(lo), float(hi)] if requested is None else requested
    sel = np.isfinite(xv) & np.isfinite(yv) & (strain >= lo - 1e-12) & (strain <= hi + 1e-12)
    nonpos = sel & ((xv <= 0) | (yv <= 0))
    use = sel & ~nonpos
    n = int(use.sum())
    base = {"x": x_name, "y": y_name, "requested_strain": req,
            "excluded_nonpositive": int(nonpos.sum()), "notes": notes}
    if n < min_points:
        return _null_fit(key, f"{n} point(s) with positive values in strain "
                              f"[{lo:.4g}, {hi:.4g}], fewer than {min_points}",
                         points=n, **base), None
    X = np.log(xv[use])
    Y = np.log(yv[use])
    fit = _loglog_core(key, X, Y, np.zeros(n, dtype=int), ref_exponent)
    if fit is None:
        return _null_fit(key, "no spread in the variable over the range", points=n,
                         **base), None
    fit["range"] = {"strain": [float(strain[use].min()), float(strain[use].max())],
                    "x": [float(xv[use].min()), float(xv[use].max())]}
    fit.update(base)
    return fit, (X, Y)


def baudequin_fit(key, eps, force, lo, hi, min_points, free_exponent, notes=None,
                  groups=None):
    """Nonlinear least squares of log F = b_g - p log(eps* - eps) over strain
    in [lo, hi] (F > 0), with p = 3/2 fixed or free, one b per group (one
    group but for pooled fits); eps* is searched in (last strain fitted,
    EPS_STAR_MAX].  Standard errors from the covariance s^2 (J^T J)^-1 of the
    log residuals.  Returns (fit, (eps, log F) used)."""
    notes = list(notes or [])
    if groups is None:
        groups = np.zeros(len(eps), dtype=int)
    sel = np.isfinite(eps) & np.isfinite(force) & (eps >= lo - 1e-12) & (eps <= hi + 1e-12)
    nonpos = sel & (force <= 0)
    use = sel & ~nonpos
    n = int(use.sum())
    g = groups[use]
    m = int(g.max()) + 1 if n else 1
    k = m + (2 if free_exponent else 1)
    need = min_points + (k - 2)
    base = {"x": "eps* - eps", "y": "force", "requested_strain": [float(lo), float(hi)],
            "excluded_nonpositive": int(nonpos.sum()), "notes": notes,
            "exponent_fixed": not free_exponent, "eps_star": None, "eps_star_stderr": None}
    if n < need:
        return _null_fit(key, f"{n} point(s) with positive load in strain "
                              f"[{lo:.4g}, {hi:.4g}], fewer than {need}",
                         points=n, **base), None
    e = eps[use]
    Y = np.log(force[use])
    emax = float(e.max())
    span = max(emax - float(e.min()), 1e-6)
    lo_star = emax + 1e-6 * max(1.0, span)
    onehot = np.zeros((n, m))
    onehot[np.arange(n), g] = 1.0
    count = onehot.sum(axis=0)

    def linear_given(es):
        """Best (b_g..., p) for a given eps*: linear least squares."""
        L = np.log(es - e)
        if free_exponent:
            A = np.column_stack([onehot, -L])
            sol, *_ = np.linalg.lstsq(A, Y, rcond=None)
            r = A @ sol - Y
            return float(r @ r), sol
        b = (onehot.T @ (Y + 1.5 * L)) / count
        r = b[g] - 1.5 * L - Y
        return float(r @ r), b

    # start: a log-spaced scan of eps* - emax
    gaps = np.geomspace(1e-5 * max(1.0, span), EPS_STAR_MAX - emax, 200)
    scan = [(linear_given(emax + gap), emax + gap) for gap in gaps]
    (_ssr0, sol0), es0 = min(scan, key=lambda t: t[0][0])

    def resid(q):
        p = q[m + 1] if free_exponent else 1.5
        return q[:m][g] - p * np.log(q[m] - e) - Y

    q0 = list(sol0[:m]) + [min(max(es0, lo_star * (1 + 1e-12) + 1e-12), EPS_STAR_MAX)]
    lb = [-np.inf] * m + [lo_star]
    ub = [np.inf] * m + [EPS_STAR_MAX]
    if free_exponent:
        q0.append(sol0[m])
        lb.append(-np.inf)
        ub.append(np.inf)
    try:
        sol = optimize.least_squares(resid, q0, bounds=(lb, ub), x_scale="jac",
                                     xtol=1e-14, ftol=1e-14, gtol=1e-14, max_nfev=2000)
    except (ValueError, np.linalg.LinAlgError) as ex:
        return _null_fit(key, f"nonlinear least squares failed: {ex}", points=n, **base), None
    q = sol.x
    r = sol.fun
    ssr = float(r @ r)
    dof = n - k
    at_bound = bool(np.isclose(q[m], lo_star, rtol=0, atol=1e-9 * max(1, span) + 1e-12)
                    or np.isclose(q[m], EPS_STAR_MAX))
    cov = None
    if dof > 0:
        J = sol.jac
        try:
            cov = np.linalg.inv(J.T @ J) * (ssr / dof)
        except np.linalg.LinAlgError:
            cov = None
    se = [math.sqrt(cov[i, i]) if cov is not None and cov[i, i] >= 0 else None
          for i in range(k)]
    if at_bound:
        notes.append("eps* at the bound of its search interval "
                     f"({lo_star:.6g}, {EPS_STAR_MAX:g}]: stderr not meaningful")
        se = [None] * k
    p = float(q[m + 1]) if free_exponent else 1.5
    sst = float(np.sum((Y - Y.mean()) ** 2))
    fit = {
        "law": LAWS[key],
        "exponent": -p,
        "exponent_stderr": se[m + 1] if free_exponent else None,
        "prefactor": _exp(float(np.mean(q[:m]))),
        "prefactor_stderr": _times(_exp(float(q[0])), se[0]) if m == 1 else None,
        "eps_star": float(q[m]),
        "eps_star_stderr": se[m],
        "range": {"strain": [float(e.min()), emax],
                  "x": [float(q[m] - emax), float(q[m] - e.min())]},
        "points": n,
        "r2_log": 1.0 - ssr / sst if sst > 0 else None,
        "rms_log_residual": math.sqrt(ssr / n),
        "reason": None,
    }
    if m > 1:
        fit["prefactors"] = [_exp(float(b)) for b in q[:m]]
    base.pop("eps_star")
    base.pop("eps_star_stderr")
    fit.update(base)
    ref = PAPER[key]
    fit["agreement"] = _agreement(fit["eps_star"], fit["eps_star_stderr"], ref["eps_star"],
                                  "eps*")
    if free_exponent:
        fit["agreement_exponent"] = _agreement(fit["exponent"], fit["exponent_stderr"],
                                               ref["exponent"])
    return fit, (e, Y)


def onset_strain(strain, values, fraction, upto=None):
    """First strain at which values reach fraction times their largest value
    (over strain <= upto if given), and that value; None if none is
    positive."""
    sel = np.isfinite(values) if upto is None else np.isfinite(values) & (strain <= upto + 1e-12)
    if not np.any(sel) or np.nanmax(values[sel]) <= 0:
        return None
    vmax = float(np.max(values[sel]))
    level = fraction * vmax
    idx = np.nonzero(sel & (values >= level) & (values > 0))[0]
    return float(strain[idx[0]]) if len(idx) else None


def analyze_run(run, settings):
    """Every fit of one run: {key: fit}, and the points used (for pooling)."""
    s = settings
    fits, used = {}, {}
    eps, F = run.strain, run.force
    split = s["split_strain"]
    end = run.strain_end
    short = []
    if end < split:
        short.append(f"the run ends at strain {end:.4g}, before {split:g}: range cut there")

    if s["from_strain"] is not None:
        eps_on = s["from_strain"]
        onset_note = f"lower bound {eps_on:g} given (--from-strain)"
    else:
        eps_on = onset_strain(eps, F, s["onset_fraction"], upto=split)
        onset_note = (f"lower bound: first strain where the load reaches "
                      f"{s['onset_fraction']:g} of its largest value up to {split:g}")
    if eps_on is None:
        for key in ("power_law_low", "van_wyk"):
            fits[key] = _null_fit(key, "no positive load up to the split strain")
    else:
        hi = min(split, end)
        fits["power_law_low"], used["power_law_low"] = loglog_fit(
            "power_law_low", run.x, F, eps, eps_on, hi, s["min_points"],
            "(phi - phi0)/phi0", "force", PAPER["power_law_low"]["exponent"],
            requested=[eps_on, split], notes=[onset_note] + short)
        u = run.phi ** 3 - run.phi0 ** 3
        fits["van_wyk"], used["van_wyk"] = loglog_fit(
            "van_wyk", u, F, eps, eps_on, hi, s["min_points"], "phi^3 - phi0^3", "force",
            PAPER["van_wyk"]["exponent"], requested=[eps_on, split],
            notes=[onset_note] + short)
    if end <= split:
        fits["power_law_high"] = _null_fit(
            "power_law_high", f"the run ends at strain {end:.4g}, not beyond {split:g}",
            requested_strain=[split, None])
    else:
        fits["power_law_high"], used["power_law_high"] = loglog_fit(
            "power_law_high", run.x, F, eps, split, end, s["min_points"],
            "(phi - phi0)/phi0", "force", PAPER["power_law_high"]["exponent"],
            requested=[split, end])
    bfrom = s["baudequin_from_strain"]
    bnotes = [] if end >= split else [f"the run ends at strain {end:.4g}"]
    for key, free in (("baudequin_fixed", False), ("baudequin_free", True)):
        if end <= bfrom:
            fits[key] = _null_fit(key, f"the run ends at strain {end:.4g}, not beyond "
                                       f"{bfrom:g}", requested_strain=[bfrom, None],
                                  exponent_fixed=not free, eps_star=None, eps_star_stderr=None)
        else:
            fits[key], used[key] = baudequin_fit(key, eps, F, bfrom, end, s["min_points"],
                                                 free, notes=bnotes)
    csplit = s["contacts_split_strain"]
    for key in ("contacts_elements", "contacts_zones", "contacts_elements_high",
                "contacts_zones_high"):
        col = CONTACT_COLUMNS[key]
        n = run.column(col)
        if n is None:
            fits[key] = _null_fit(key, f"history.csv has no {col} column")
            continue
        if key.endswith("_high"):
            if end <= csplit:
                fits[key] = _null_fit(key, f"the run ends at strain {end:.4g}, not beyond "
                                           f"{csplit:g}", requested_strain=[csplit, None])
                continue
            fits[key], used[key] = loglog_fit(
                key, run.phi, n, eps, csplit, end, s["min_points"], "phi", col,
                PAPER[key]["exponent"], requested=[csplit, end],
                notes=[f"from strain {csplit:g} (--contacts-split), the network formed"])
            continue
        on = onset_strain(eps, n, s["onset_fraction"])
        if on is None:
            fits[key] = _null_fit(key, f"{col} is never positive")
            continue
        fits[key], used[key] = loglog_fit(
            key, run.phi, n, eps, on, end, s["min_points"], "phi", col,
            PAPER[key]["exponent"], requested=[on, end],
            notes=[f"lower bound: first strain where {col} reaches "
                   f"{s['onset_fraction']:g} of its largest value"])
    return fits, used


def pooled_fit(key, pieces, settings):
    """One fit of the points of several samples together: a common exponent
    (and eps*), one prefactor per sample (`prefactors`; `prefactor` is their
    geometric mean)."""
    pieces = [p for p in pieces if p is not None]
    if not pieces:
        return _null_fit(key, "no sample has points for this fit")
    groups = np.concatenate([np.full(len(p[0]), i, dtype=int) for i, p in enumerate(pieces)])
    if key.startswith("baudequin"):
        e = np.concatenate([p[0] for p in pieces])
        F = np.exp(np.concatenate([p[1] for p in pieces]))
        fit, _ = baudequin_fit(key, e, F, -np.inf, np.inf, settings["min_points"],
                               key == "baudequin_free", groups=groups)
        fit["requested_strain"] = None
        if fit.get("range"):
            fit["range"]["strain"] = None
        return fit
    X = np.concatenate([p[0] for p in pieces])
    Y = np.concatenate([p[1] for p in pieces])
    fit = _loglog_core(key, X, Y, groups, PAPER[key]["exponent"])
    if fit is None:
        return _null_fit(key, "no spread in the variable over the range", points=len(X))
    fit["range"] = {"strain": None, "x": [float(np.exp(X.min())), float(np.exp(X.max()))]}
    fit.update({"requested_strain": None, "excluded_nonpositive": 0, "notes": []})
    return fit


def summarise(key, runs, per_run, used, settings):
    """Mean and spread across samples of one fit, and the pooled fit."""
    vals = [(r.name, per_run[r.name][key]) for r in runs]
    good = [(n, f) for n, f in vals if f.get("exponent") is not None]
    out = {"law": LAWS[key], "samples": len(runs), "fitted": len(good),
           "values": [{"sample": n, "exponent": f.get("exponent"),
                       "exponent_stderr": f.get("exponent_stderr"),
                       **({"eps_star": f.get("eps_star")} if key.startswith("baudequin") else {})}
                      for n, f in vals]}
    stats_of = ["exponent"] + (["eps_star"] if key.startswith("baudequin") else [])
    for q in stats_of:
        v = np.array([f[q] for _, f in good if f.get(q) is not None], dtype=float)
        m = len(v)
        out[f"{q}_mean"] = float(v.mean()) if m else None
        out[f"{q}_std"] = float(v.std(ddof=1)) if m >= 2 else None
        out[f"{q}_sem"] = float(v.std(ddof=1) / math.sqrt(m)) if m >= 2 else None
    if key == "baudequin_fixed":
        out["exponent_std"] = None
        out["exponent_sem"] = None
    out["pooled"] = pooled_fit(key, [used[r.name].get(key) for r in runs], settings)
    ref = PAPER[key]
    q = "eps_star" if key.startswith("baudequin") else "exponent"
    err = out[f"{q}_sem"]
    if len(good) == 1:
        # one sample: its own fit's stderr
        err = good[0][1].get(f"{q}_stderr")
    out["agreement"] = _agreement(out[f"{q}_mean"], err, ref[q],
                                  "eps*" if q == "eps_star" else "exponent")
    if not good:
        reasons = sorted({f.get("reason") for _, f in vals if f.get("reason")})
        out["reason"] = "no sample has this fit: " + "; ".join(reasons)
    return out


def solver_stats(run):
    """Increments, Newton iterations, cut-backs, energies and penetration."""
    h = run.history
    n = len(run.strain)

    def col_sum(name):
        c = h.get(name)
        return int(np.nansum(c)) if c is not None else None

    def col_last(name):
        c = h.get(name)
        return float(c[-1]) if c is not None and len(c) else None

    def col_max(name):
        c = h.get(name)
        return float(np.nanmax(c)) if c is not None and np.any(np.isfinite(c)) else None

    it = col_sum("newton_iterations")
    work = col_last("external_work")
    stab = col_last("stabilization_energy")
    wall = run.metadata.get("wall_time_s")
    if not isinstance(wall, (int, float)):
        wall = col_last("wall_time")
    ratio = stab / work if (work not in (None, 0.0) and stab is not None) else None
    stored = [col_last(k) for k in ("elastic_energy", "friction_dissipation",
                                    "stabilization_energy")]
    balance = (sum(stored) / work if work not in (None, 0.0) and None not in stored
               else None)
    rebuild = col_last("contact_rebuild_energy")  # absent before session 14's histories
    rebuild_ratio = rebuild / work if (work not in (None, 0.0) and rebuild is not None) else None
    return {
        "increments": n,
        "newton_iterations": it,
        "newton_per_increment": it / n if it is not None and n else None,
        "cutbacks": col_sum("cutbacks"),
        "stabilization_energy": stab,
        "external_work": work,
        "stabilization_fraction": ratio,
        "work_balance": balance,
        "contact_rebuild_fraction": rebuild_ratio,
        "elastic_energy": col_last("elastic_energy"),
        "friction_dissipation": col_last("friction_dissipation"),
        "max_penetration": col_max("max_penetration"),
        "wall_time_s": float(wall) if wall is not None else None,
        "threads": run.metadata.get("threads"),
        "exit_status": run.metadata.get("exit_status"),
        "message": run.metadata.get("message"),
        "final_active_contacts": col_last("active_contacts"),
        "final_contact_zones": col_last("contact_zones"),
        "energy_losses": energy_losses(run),
    }


def energy_losses(run):
    """Where the work balance goes, increment by increment: each increment's loss is its
    external work less what it stored and dissipated (dW - dE - dD - dS, from the history's
    cumulative columns; positive: energy found nowhere, as in an instability crossed in one
    step). Returns the net loss over the work, the loss of the increments whose load fell
    (however little: collapses among them) over the work, the largest single loss and the
    largest single increment's share of the work; None where a column is missing or no work
    was done."""
    h = run.history
    names = ("external_work", "elastic_energy", "friction_dissipation", "stabilization_energy",
             "force", "strain")
    if any(h.get(k) is None for k in names):
        return None
    work, elastic, friction, stab, force, strain = (np.asarray(h[k], float) for k in names)
    if not len(work) or not np.all(np.isfinite(work)) or not work[-1] > 0.0:
        return None

    def steps(c):
        return np.diff(np.concatenate([[0.0], c]))

    d_work = steps(work)
    loss = d_work - steps(elastic) - steps(friction) - steps(stab)
    if not np.all(np.isfinite(loss)):
        return None
    force_before = np.concatenate([[0.0], force[:-1]])
    falling = force < force_before
    rebuild = h.get("contact_rebuild_energy")
    d_rebuild = steps(np.asarray(rebuild, float)) if rebuild is not None else None
    increment = h.get("increment")
    k = int(np.argmax(loss))
    w = float(work[-1])
    largest = {
        "increment": int(increment[k]) if increment is not None else k + 1,
        "strain": float(strain[k]),
        "loss_fraction": float(loss[k]) / w,
        "work_fraction": float(d_work[k]) / w,
        "force_before": float(force_before[k]),
        "force_after": float(force[k]),
        "rebuild_fraction": float(d_rebuild[k]) / w if d_rebuild is not None else None,
    }
    return {
        "net_loss_fraction": float(np.sum(loss)) / w,
        "loss_where_load_fell_fraction": float(np.sum(loss[falling])) / w,
        "increments_where_load_fell": int(np.count_nonzero(falling)),
        "largest_increment_work_fraction": float(np.max(d_work)) / w,
        "largest_loss": largest,
    }


def run_parameters(run):
    """The case parameters that matter to the comparison."""
    c = run.case

    def get(section, key):
        block = c.get(section)
        return block.get(key) if isinstance(block, dict) else None

    st = run.stats or {}
    crimp = st.get("crimp") if isinstance(st.get("crimp"), dict) else {}
    return {
        "box": get("sample", "box") or (run.sample or {}).get("box"),
        "radius": get("sample", "radius"),
        "volume_fraction_target": get("sample", "volume_fraction"),
        "phi0": run.phi0,
        "fibres": st.get("fibres", run.metadata.get("fibres")),
        "bending_angle_deg": run.bending,
        "measured_crimp_mean": crimp.get("mean"),
        "seed": run.seed,
        "young_modulus": get("material", "young_modulus"),
        "poisson_ratio": get("material", "poisson_ratio"),
        "friction": get("contact", "friction"),
        "compression_axis": run.axis,
        "lateral": get("compression", "lateral"),
        "stabilization": get("compression", "stabilization"),
        "strain_target": run.strain_target,
        "strain_reached": run.strain_end,
        "increments_asked": get("loading", "increments"),
    }


# --------------------------------------------------------------------------
# Figures
# --------------------------------------------------------------------------

def crimp_colours(groups):
    """Colour per crimp group key, ordered by amplitude."""
    palette = ["#1f77b4", "#d62728", "#2ca02c", "#9467bd", "#ff7f0e", "#8c564b",
               "#e377c2", "#17becf"]
    return {g: palette[i % len(palette)] for i, g in enumerate(groups)}


SEED_STYLES = ["-", "--", ":", "-."]


def _style(run, colours, seed_index):
    return dict(color=colours[run.crimp_key], ls=SEED_STYLES[seed_index % len(SEED_STYLES)],
                lw=1.4)


def _umask_mode():
    mask = os.umask(0)
    os.umask(mask)
    return 0o666 & ~mask


def _atomic_write(path, binary, write, suffix=""):
    """Write `path` atomically: `write(file)` into a temporary file beside it, then rename."""
    d = os.path.dirname(os.path.abspath(path))
    fd, tmp = tempfile.mkstemp(prefix=".analyze-", suffix=suffix, dir=d)
    try:
        with os.fdopen(fd, "wb" if binary else "w",
                       **({} if binary else {"encoding": "utf-8"})) as fh:
            write(fh)
        os.chmod(tmp, _umask_mode())
        os.replace(tmp, path)
    except BaseException:
        try:
            os.unlink(tmp)
        except OSError:
            pass
        raise


def _save(fig, path):
    """Write the figure atomically (temporary file, then rename)."""
    try:
        _atomic_write(path, True,
                      lambda fh: fig.savefig(fh, format="png", dpi=DPI), ".png")
    finally:
        plt.close(fig)


def _figure(size, ncols=1):
    fig, axes = plt.subplots(1, ncols, figsize=(size[0] / DPI, size[1] / DPI), dpi=DPI)
    return fig, np.atleast_1d(axes)


def _label(run):
    """Crimp and seed, or the sample's name where those do not tell runs apart."""
    if getattr(run, "display", None):
        return run.display
    seed = "?" if run.seed is None else run.seed
    return f"{run.crimp_label}, seed {seed}"


def _ref_line(ax, x0, x1, y0, slope, text, **kw):
    """A line of the given log-log slope through (x0, y0), to x1."""
    xs = np.array([x0, x1])
    ax.plot(xs, y0 * (xs / x0) ** slope, color="k", lw=1.2, **kw)
    xm = math.sqrt(x0 * x1)
    ax.annotate(text, (xm, y0 * (xm / x0) ** slope), fontsize=9, ha="left", va="top",
                textcoords="offset points", xytext=(6, -4))


def _finish(fig, axes, title):
    for ax in axes:
        ax.grid(True, which="both", lw=0.3, alpha=0.5)
        handles, _ = ax.get_legend_handles_labels()
        if handles:
            ax.legend(fontsize=8, loc="best")
    fig.suptitle(title, fontsize=12)
    # fixed margins (tight_layout costs half the time of a figure)
    wide = len(axes) > 1
    fig.subplots_adjust(left=0.065 if wide else 0.09, right=0.98, bottom=0.1, top=0.88,
                        wspace=0.22)


def plot_loading(runs, order, colours, path):
    fig, axes = _figure(WIDE_PLOT_SIZE, 2)
    for r in runs:
        kw = _style(r, colours, order[r.name])
        axes[0].plot(r.strain, r.force, label=_label(r), **kw)
        pos = r.force > 0
        axes[1].semilogy(r.strain[pos], r.force[pos], **kw)
    for ax in axes:
        ax.set_xlabel("strain  eps = 1 - H/H0")
        ax.set_ylabel("load F")
    axes[1].set_title("log scale (F > 0)", fontsize=10)
    _finish(fig, axes, "Loading curves")
    _save(fig, path)


def plot_power_law(runs, order, colours, fits, settings, path):
    fig, axes = _figure(PLOT_SIZE)
    ax = axes[0]
    anchor = None
    for r in runs:
        kw = _style(r, colours, order[r.name])
        pos = (r.force > 0) & (r.x > 0)
        ax.loglog(r.x[pos], r.force[pos], label=_label(r), alpha=0.85, **kw)
        for key in ("power_law_low", "power_law_high"):
            f = fits[r.name][key]
            if f.get("exponent") is not None and f.get("prefactor") is not None:
                xs = np.array(f["range"]["x"])
                ax.loglog(xs, f["prefactor"] * xs ** f["exponent"], color="k", lw=0.6,
                          ls="--", alpha=0.7)
                if key == "power_law_low" and anchor is None:
                    anchor = (xs[0], f["prefactor"] * xs[0] ** f["exponent"] * 0.3)
    split_x = settings["split_strain"] / (1.0 - settings["split_strain"])
    ax.axvline(split_x, color="0.4", lw=0.8, ls=":")
    ax.annotate(f"{settings['split_strain']:.0%} compression", (split_x, 0.02),
                xycoords=("data", "axes fraction"), rotation=90, fontsize=8,
                textcoords="offset points", xytext=(-10, 0))
    if anchor is not None:
        _ref_line(ax, anchor[0], split_x, anchor[1], 1.5, "slope 3/2 (paper)")
    ax.set_xlabel("(phi - phi0) / phi0")
    ax.set_ylabel("load F")
    _finish(fig, axes, "Load against the relative change of volume fraction (seed Fig. 8);"
                       " dashed: fits")
    _save(fig, path)


def plot_van_wyk(runs, order, colours, fits, path):
    fig, axes = _figure(WIDE_PLOT_SIZE, 2)
    anchor = None
    for r in runs:
        kw = _style(r, colours, order[r.name])
        u = r.phi ** 3 - r.phi0 ** 3
        axes[0].plot(u, r.force, label=_label(r), **kw)
        pos = (u > 0) & (r.force > 0)
        axes[1].loglog(u[pos], r.force[pos], **kw)
        f = fits[r.name]["van_wyk"]
        if f.get("exponent") is not None and f["reference"]["prefactor"] is not None:
            us = np.array(f["range"]["x"])
            k = f["reference"]["prefactor"]
            axes[0].plot(us, k * us, color="k", lw=0.6, ls="--", alpha=0.7)
            axes[1].loglog(us, k * us, color="k", lw=0.6, ls="--", alpha=0.7)
            if anchor is None:
                anchor = (us[0], us[1], k * us[0] * 0.3)
    if anchor is not None:
        _ref_line(axes[1], anchor[0], anchor[1], anchor[2], 1.0, "slope 1 (van Wyk)")
    for ax in axes:
        ax.set_xlabel("phi^3 - phi0^3")
        ax.set_ylabel("load F")
    axes[1].set_title("log-log; dashed: F = K (phi^3 - phi0^3) fitted", fontsize=10)
    _finish(fig, axes, "Comparison with van Wyk's law (seed Fig. 7)")
    _save(fig, path)


def plot_baudequin(runs, order, colours, fits, path):
    fig, axes = _figure(PLOT_SIZE)
    ax = axes[0]
    anchor = None
    for r in runs:
        kw = _style(r, colours, order[r.name])
        f = fits[r.name]["baudequin_fixed"]
        es = f.get("eps_star")
        tag = f"eps* = {es:.3f}" if es is not None else "eps* = 0.96 (no fit)"
        es = 0.96 if es is None else es
        d = es - r.strain
        pos = (d > 0) & (r.force > 0)
        ax.loglog(d[pos], r.force[pos], label=f"{_label(r)}, {tag}", **kw)
        if f.get("exponent") is not None and f.get("prefactor") is not None:
            ds = np.array(f["range"]["x"])
            ax.loglog(ds, f["prefactor"] * ds ** -1.5, color="k", lw=0.6, ls="--", alpha=0.7)
            if anchor is None:
                anchor = (ds[0], ds[1], f["prefactor"] * ds[0] ** -1.5 * 3.0)
    if anchor is not None:
        _ref_line(ax, anchor[0], anchor[1], anchor[2], -1.5, "slope -3/2 (Baudequin)")
    ax.set_xlabel("eps* - eps")
    ax.set_ylabel("load F")
    _finish(fig, axes, "Load at high compression against eps* - eps (seed Fig. 9);"
                       " eps* fitted per sample")
    _save(fig, path)


def plot_contacts(runs, order, colours, fits, path):
    fig, axes = _figure(WIDE_PLOT_SIZE, 2)
    for ax, key, col, title in ((axes[0], "contacts_elements", "active_contacts",
                                 "active contact elements"),
                                (axes[1], "contacts_zones", "contact_zones",
                                 "contact zones")):
        anchor = None
        for r in runs:
            n = r.column(col)
            if n is None:
                continue
            kw = _style(r, colours, order[r.name])
            pos = n > 0
            ax.loglog(r.phi[pos], n[pos], label=_label(r), **kw)
            for fit_key, ls in ((key, "--"), (key + "_high", ":")):
                f = fits[r.name].get(fit_key, {})
                if f.get("exponent") is None or f.get("prefactor") is None:
                    continue
                ps = np.array(f["range"]["x"])
                ax.loglog(ps, f["prefactor"] * ps ** f["exponent"], color="k", lw=0.6,
                          ls=ls, alpha=0.7)
                # the paper's 2/3 drawn under the densification range, where it compares
                if fit_key.endswith("_high") and anchor is None:
                    anchor = (ps[0], ps[1], f["prefactor"] * ps[0] ** f["exponent"] * 0.5)
        if anchor is not None:
            _ref_line(ax, anchor[0], anchor[1], anchor[2], 2.0 / 3.0, "slope 2/3 (paper)")
        ax.set_xlabel("volume fraction phi (nominal)")
        ax.set_ylabel(title)
        ax.set_title(title, fontsize=10)
    _finish(fig, axes, "Number of contacts against volume fraction (seed Fig. 10); "
                       "dashed: fits from the onset, dotted: from the split strain")
    _save(fig, path)


def configurations_layout(runs):
    """Rows of samples: each crimp group (by amplitude) takes
    ceil(k / CONFIG_SAMPLES_PER_ROW) rows; each sample two panels (initial,
    final).  Returns (rows, number of rows, number of panel columns)."""
    groups = {}
    for r in runs:
        groups.setdefault(r.crimp_key, []).append(r)
    rows = []
    for key in sorted(groups):
        members = sorted(groups[key], key=lambda r: (r.seed is None, r.seed, r.name))
        for i in range(0, len(members), CONFIG_SAMPLES_PER_ROW):
            rows.append(members[i:i + CONFIG_SAMPLES_PER_ROW])
    ncols = 2 * max(len(r) for r in rows)
    return rows, len(rows), ncols


def configurations_size(nrows, ncols):
    """Pixel size (width, height) of configurations.png."""
    return (ncols * PANEL_PX, nrows * PANEL_PX + CONFIG_HEADER_PX)


def _wrap_pieces(points, box):
    """Positions wrapped into the box, split where they jump across it."""
    p = np.mod(points, box)
    return plot_sample.split_periodic_jumps(p, box)


def _draw_fibres(ax, box, polylines, radii, title, limits=None, elev=22.0, azim=-58.0,
                 face_budget=40_000):
    """Shaded tubes of the polylines, wrapped into the periodic box, in a 3D
    axis (plot_sample's mesh and shading); the axes span `limits` (default
    the box), so that a compressed box is drawn to the scale of the initial
    one."""
    limits = box if limits is None else limits
    eps = 1e-9 * float(box.max())
    pieces = []
    for fi, (pts, rad) in enumerate(zip(polylines, radii)):
        for piece in _wrap_pieces(pts, box):
            piece = plot_sample.drop_duplicate_points(piece, eps)
            if len(piece) >= 2:
                pieces.append((piece, rad, fi))
    sides = 8
    total = sum(len(p[0]) - 1 for p in pieces) * sides
    stride = max(1, int(math.ceil(total / face_budget)))
    pieces = [(plot_sample.subsample(p, stride), r, fi) for p, r, fi in pieces]
    verts, normals, owner = plot_sample.build_tubes(pieces, sides)
    ax.computed_zorder = False
    ax.view_init(elev=elev, azim=azim)
    ax.set_xlim(0, limits[0])
    ax.set_ylim(0, limits[1])
    ax.set_zlim(0, limits[2])
    ax.set_box_aspect(np.array(limits, dtype=float), zoom=0.95)
    ax.set_axis_off()
    corners, edges = plot_sample.box_edges(box)
    for a, b in edges:
        seg = corners[[a, b]]
        ax.plot(seg[:, 0], seg[:, 1], seg[:, 2], color=(0.3, 0.3, 0.35), lw=0.6, alpha=0.7)
    if len(verts):
        base, _ = plot_sample.fibre_colours([fi for _, _, fi in pieces], None, box, "fibre")
        eye, right, up = plot_sample.view_vectors(elev, azim)
        light = plot_sample._normalize(0.85 * eye + 0.55 * up - 0.45 * right)
        rgb = plot_sample.shade(base[owner], normals, eye, light)
        from mpl_toolkits.mplot3d.art3d import Poly3DCollection
        coll = Poly3DCollection(verts, zsort="average")
        rgba = np.concatenate([rgb, np.ones((len(rgb), 1))], axis=1)
        coll.set_facecolor(rgba)
        coll.set_edgecolor(rgba)
        coll.set_linewidth(0.2)
        ax.add_collection3d(coll)
    ax.set_title(title, fontsize=9, pad=0)


def _final_polylines(run):
    """Final node positions per fibre (nodes.csv, else the last .vtp)."""
    nodes = read_nodes(os.path.join(run.path, "nodes.csv"))
    source = "nodes.csv"
    if nodes is None:
        nodes = read_last_vtp(run.path)
        source = "last vtk/fibres_*.vtp"
    if nodes is None:
        return None, None
    return [nodes[k] for k in sorted(nodes)], source


def plot_configurations(runs, path, log):
    rows, nrows, ncols = configurations_layout(runs)
    size = configurations_size(nrows, ncols)
    fig = plt.figure(figsize=(size[0] / DPI, size[1] / DPI), dpi=DPI)
    hfrac = CONFIG_HEADER_PX / size[1]
    cell_h = (1.0 - hfrac) / nrows
    cell_w = 1.0 / ncols
    notes = []
    axis_index = {"x": 0, "y": 1, "z": 2}
    for i, group in enumerate(rows):
        for j, r in enumerate(group):
            sample = None
            if r.sample is not None:
                try:
                    sample = plot_sample.load_sample(os.path.join(r.path, "sample.json"))
                except plot_sample.SampleError as e:
                    notes.append(f"{r.name}: {e}")
            final, source = _final_polylines(r)
            for k, which in enumerate(("initial", "final")):
                ax = fig.add_axes([(2 * j + k) * cell_w, 1.0 - hfrac - (i + 1) * cell_h,
                                   cell_w, cell_h], projection="3d")
                if sample is None:
                    ax.set_axis_off()
                    ax.text2D(0.5, 0.5, f"{r.name}\nno sample.json", ha="center",
                              transform=ax.transAxes, fontsize=8)
                    continue
                box0, _seed, fibres = sample
                radii = [fb["radius"] for fb in fibres]
                if which == "initial":
                    _draw_fibres(ax, np.array(box0, dtype=float),
                                 [fb["points"] for fb in fibres], radii,
                                 f"{_label(r)}: initial")
                    continue
                if final is None:
                    ax.set_axis_off()
                    ax.text2D(0.5, 0.5, f"{r.name}\nno nodes.csv or .vtp", ha="center",
                              transform=ax.transAxes, fontsize=8)
                    notes.append(f"{r.name}: no final configuration (nodes.csv or vtk/)")
                    continue
                box = np.array(box0, dtype=float)
                hcol = r.column("box_height")
                a = axis_index[r.axis]
                if hcol is not None and np.isfinite(hcol[-1]):
                    box[a] = float(hcol[-1])
                else:
                    box[a] = box0[a] * (1.0 - r.strain_end)
                if len(radii) != len(final):
                    radii = [radii[0] if radii else 0.01] * len(final)
                _draw_fibres(ax, box, final, radii,
                             f"{_label(r)}: strain {r.strain_end:.3g}",
                             limits=np.array(box0, dtype=float))
    fig.suptitle("Initial and final configurations (seed Fig. 6)\nrows: by crimp "
                 "(bending angle), then seed", fontsize=11, y=1.0 - 0.1 * hfrac, va="top")
    _save(fig, path)
    for n in notes:
        log(f"warning: {n}")
    return size, notes


# --------------------------------------------------------------------------
# Report
# --------------------------------------------------------------------------

def _f(v, fmt="{:.3g}"):
    if v is None:
        return "-"
    if isinstance(v, float) and not np.isfinite(v):
        return "-"
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_f(x, fmt) for x in v) + "]"
    if isinstance(v, (int, np.integer)) and not isinstance(v, bool):
        return str(v)
    if isinstance(v, (float, np.floating)):
        return fmt.format(v)
    return str(v)


def _pm(v, se, fmt="{:.3f}"):
    if v is None:
        return "-"
    return fmt.format(v) + (" ± " + fmt.format(se) if se is not None else "")


def _measured(fit):
    """Text of a per-sample fit's main number."""
    if fit.get("exponent") is None:
        return "null: " + (fit.get("reason") or "")
    if "eps_star" in fit and fit.get("eps_star") is not None:
        s = "eps* " + _pm(fit["eps_star"], fit.get("eps_star_stderr"))
        if not fit.get("exponent_fixed"):
            s += ", exponent " + _pm(fit["exponent"], fit.get("exponent_stderr"))
        return s
    return _pm(fit["exponent"], fit.get("exponent_stderr"))


def _range_text(fit):
    r = fit.get("range")
    if not r:
        return "-"
    s = r.get("strain")
    return f"strain {s[0]:.3g}-{s[1]:.3g}" if s else "pooled"


def build_report(result, runs, figures):
    """The report as a list of blocks: ('h', level, text), ('p', text),
    ('table', header, rows), ('img', file, caption)."""
    B = []
    s = result["settings"]
    B.append(("h", 1, "Compression analysis"))
    B.append(("p", f"Input: `{result['input']}` ({result['kind']}, {len(runs)} run(s) "
                   f"analysed, {len(result['skipped'])} skipped). Written "
                   f"{result['generated_utc']} by scripts/analyze.py."))
    # ---- runs
    B.append(("h", 2, "Runs"))
    rows = []
    for smp in result["samples"]:
        p = smp["parameters"]
        rows.append([smp["name"], smp["crimp"]["label"], _f(smp["seed"]), _f(p["fibres"]),
                     _f(p["phi0"], "{:.4f}"), _f(p["measured_crimp_mean"], "{:.3f}"),
                     _f(p["strain_target"]), _f(p["strain_reached"], "{:.4f}"),
                     "yes" if smp["complete"] else "no"])
    B.append(("table", ["sample", "crimp (bending)", "seed", "fibres", "phi0",
                        "measured crimp", "strain asked", "strain reached", "complete"], rows))
    for sk in result["skipped"]:
        B.append(("p", f"Skipped: `{sk.get('path')}`: {sk['reason']}"))
    p0 = result["samples"][0]["parameters"]
    B.append(("p", "Case (first run): box " + _f(p0["box"]) + ", radius " + _f(p0["radius"])
              + ", E " + _f(p0["young_modulus"]) + ", nu " + _f(p0["poisson_ratio"])
              + ", friction " + _f(p0["friction"]) + ", compression along "
              + _f(p0["compression_axis"]) + " (" + _f(p0["lateral"]) + "), stabilization "
              + _f(p0["stabilization"]) + ", increments asked " + _f(p0["increments_asked"])
              + "."))
    # ---- definitions
    B.append(("h", 2, "What is fitted"))
    lb = (f"the strain given by --from-strain ({s['from_strain']:g})"
          if s["from_strain"] is not None else
          f"the first strain at which the load reaches {s['onset_fraction']:g} of its "
          f"largest value up to strain {s['split_strain']:g}")
    B.append(("p", "All fits are least squares on the logarithms (log F, log n). "
                   "eps = 1 - H/H0 (the `strain` column), phi the nominal volume fraction "
                   "(`volume_fraction`, phi0 H0/H), phi0 = phi (1 - eps). Points with a "
                   "non-positive value are left out of a log fit and counted (`excluded`). "
                   f"A fit needs at least {s['min_points']} points (one more for three "
                   "parameters); otherwise it is null with its reason."))
    B.append(("table", ["fit", "law", "range (strain)"], [
        ["power_law_low", LAWS["power_law_low"], f"[eps_on, {s['split_strain']:g}]"],
        ["power_law_high", LAWS["power_law_high"], f"[{s['split_strain']:g}, end]"],
        ["van_wyk", LAWS["van_wyk"], f"[eps_on, {s['split_strain']:g}]"],
        ["baudequin_fixed", LAWS["baudequin_fixed"] + " (B, eps* fitted)",
         f"[{s['baudequin_from_strain']:g}, end]"],
        ["baudequin_free", LAWS["baudequin_free"] + " (B, eps*, p fitted)",
         f"[{s['baudequin_from_strain']:g}, end]"],
        ["contacts_elements", LAWS["contacts_elements"] + " (`active_contacts`)",
         "[eps_on,n, end]"],
        ["contacts_zones", LAWS["contacts_zones"] + " (`contact_zones`)", "[eps_on,n, end]"],
        ["contacts_elements_high", LAWS["contacts_elements_high"] + " (`active_contacts`)",
         f"[{s['contacts_split_strain']:g}, end]"],
        ["contacts_zones_high", LAWS["contacts_zones_high"] + " (`contact_zones`)",
         f"[{s['contacts_split_strain']:g}, end]"],
    ]))
    B.append(("p", f"eps_on is {lb}: before it the load is small and, before the contacts "
                   "percolate, mostly viscous (docs/theory.md section 6). eps_on,n is the first "
                   f"strain at which the count reaches {s['onset_fraction']:g} of its largest "
                   "value (and at least 1). Baudequin: eps* is searched beyond the last strain "
                   "fitted; B and eps* (and p) by nonlinear least squares on log F. The "
                   "stderr are those of the least squares (residuals taken independent); "
                   "the residuals of a loading curve are correlated, so they understate the "
                   "uncertainty: the spread across seeds is the better measure. Agreement is "
                   "stated as 'within 2 stderr' or the distance in stderr; for the mean "
                   "across samples the stderr is that of the mean (std / sqrt(m))."))
    # ---- results vs paper
    B.append(("h", 2, "Measured against the paper"))
    ens = result["ensemble"]["fits"]
    rows = []
    for key in FIT_KEYS:
        e = ens[key]
        pooled = e["pooled"]
        if key.startswith("baudequin"):
            paper = "eps* 0.96" + ("" if key == "baudequin_fixed" else ", p 3/2")
            mean = _pm(e.get("eps_star_mean"), e.get("eps_star_std"))
            pooled_t = _measured(pooled)
        else:
            paper = {"power_law_low": "3/2", "power_law_high": "about 5", "van_wyk": "1",
                     "contacts_elements": "2/3", "contacts_zones": "2/3",
                     "contacts_elements_high": "2/3", "contacts_zones_high": "2/3"}[key]
            mean = _pm(e.get("exponent_mean"), e.get("exponent_std"))
            pooled_t = _measured(pooled)
        rows.append([key, LAWS[key], paper, f"{mean} ({e['fitted']}/{e['samples']})",
                     pooled_t, e["agreement"]])
    B.append(("table", ["fit", "law", "paper", "mean ± std across samples (fitted/all)",
                        "pooled fit ± stderr", "agreement of the mean"], rows))
    B.append(("p", "Correlation, as the paper compares it (rms of the log residuals with the "
                   "exponent fixed at the law's, over the same range [eps_on, "
                   f"{s['split_strain']:g}]):"))
    rows = []
    for smp in result["samples"]:
        a = smp["fits"]["power_law_low"].get("reference")
        b = smp["fits"]["van_wyk"].get("reference")
        better = "-"
        if a and b:
            better = "(phi-phi0)/phi0" if a["rms_log_residual"] < b["rms_log_residual"] \
                else "van Wyk"
        rows.append([smp["name"], _f(a["rms_log_residual"] if a else None),
                     _f(b["rms_log_residual"] if b else None), better])
    B.append(("table", ["sample", "rms, F ~ x^(3/2)", "rms, F ~ phi^3 - phi0^3",
                        "closer"], rows))
    # ---- per crimp
    B.append(("h", 2, "Per crimp"))
    for g in result["crimps"]:
        B.append(("h", 3, f"Crimp {g['label']} ({len(g['samples'])} sample(s): "
                          f"{', '.join(g['samples'])})"))
        rows = []
        for key in FIT_KEYS:
            e = g["fits"][key]
            q = "eps_star" if key.startswith("baudequin") else "exponent"
            rows.append([key, f"{_pm(e.get(q + '_mean'), e.get(q + '_std'))} "
                              f"({e['fitted']}/{e['samples']})",
                         _measured(e["pooled"]), e["agreement"]])
        B.append(("table", ["fit", "mean ± std (exponent; eps* for Baudequin)",
                            "pooled fit", "agreement of the mean"], rows))
    # ---- per sample
    B.append(("h", 2, "Per sample"))
    for smp in result["samples"]:
        B.append(("h", 3, f"{smp['name']} (crimp {smp['crimp']['label']}, seed "
                          f"{_f(smp['seed'])})"))
        rows = []
        for key in FIT_KEYS:
            f = smp["fits"][key]
            rows.append([key, _measured(f), _range_text(f), _f(f.get("points")),
                         _f(f.get("excluded_nonpositive")), _f(f.get("r2_log"), "{:.4f}"),
                         f.get("agreement", "-") if f.get("exponent") is not None else "-"])
        B.append(("table", ["fit", "measured", "range", "points", "excluded", "R2 (log)",
                            "agreement"], rows))
        for n in smp["notes"]:
            B.append(("p", f"Note: {n}"))
    # ---- solver
    B.append(("h", 2, "Run times and solver"))
    rows = []
    for smp in result["samples"]:
        v = smp["solver"]
        rows.append([smp["name"], _f(v["increments"]), _f(v["newton_iterations"]),
                     _f(v["newton_per_increment"], "{:.2f}"), _f(v["cutbacks"]),
                     _f(v["stabilization_fraction"], "{:.3f}"),
                     _f(v["work_balance"], "{:.4f}"),
                     _f(v["contact_rebuild_fraction"], "{:.3f}"),
                     _f(v["max_penetration"], "{:.3g}"), _f(v["wall_time_s"], "{:.1f}"),
                     _f(v["threads"]), _f(v["exit_status"])])
    B.append(("table", ["sample", "increments", "Newton iterations", "per increment",
                        "cut-backs", "stabilization / external work",
                        "work balance (stored + dissipated) / work",
                        "contact rebuilds / work", "largest penetration (/ radius)",
                        "wall time (s)", "threads", "exit"], rows))
    # ---- where the balance goes
    B.append(("h", 2, "Where the work balance goes"))
    B.append(("p", "Each increment's loss is its external work less what it stored and "
                   "dissipated (elastic energy, friction, stabilization); positive losses are "
                   "energy found nowhere, as when an instability is crossed in one step. A "
                   "quasi-static solution has no path between two equilibria through a collapse "
                   "of the load: what the sample releases there goes into friction, into the "
                   "stabilization where the steps are short enough for it to act, or nowhere "
                   "(docs/theory.md, \"Work balance, measured\")."))
    rows = []
    for smp in result["samples"]:
        v = smp["solver"]
        e = v.get("energy_losses")
        if e is None:
            rows.append([smp["name"], _f(v["work_balance"], "{:.4f}")] + ["-"] * 6)
            continue
        big = e["largest_loss"]
        rows.append([smp["name"], _f(v["work_balance"], "{:.4f}"),
                     _f(100.0 * e["net_loss_fraction"], "{:.2f}"),
                     _f(100.0 * e["loss_where_load_fell_fraction"], "{:.2f}"),
                     _f(e["increments_where_load_fell"]),
                     f"{100.0 * big['loss_fraction']:.2f} at strain {big['strain']:.4f} "
                     f"(increment {big['increment']}, load {big['force_before']:.4g} to "
                     f"{big['force_after']:.4g})",
                     _f(100.0 * big["work_fraction"], "{:.2f}"),
                     _f(100.0 * e["largest_increment_work_fraction"], "{:.2f}")])
    B.append(("table", ["sample", "work balance", "net loss (% of work)",
                        "loss in increments whose load fell (% of work)",
                        "increments whose load fell",
                        "largest loss of one increment (% of work)",
                        "its work (% of work)", "largest work of one increment (%)"], rows))
    # ---- figures
    B.append(("h", 2, "Figures"))
    for name, caption in figures:
        B.append(("img", name, caption))
    return B


def _md_cell(text):
    return str(text).replace("|", "\\|").replace("\n", " ")


def render_markdown(blocks):
    out = []
    for b in blocks:
        if b[0] == "h":
            out.append("#" * b[1] + " " + b[2])
        elif b[0] == "p":
            out.append(b[1])
        elif b[0] == "table":
            out.append("| " + " | ".join(_md_cell(h) for h in b[1]) + " |")
            out.append("|" + "---|" * len(b[1]))
            for r in b[2]:
                out.append("| " + " | ".join(_md_cell(c) for c in r) + " |")
        elif b[0] == "img":
            out.append(f"![{b[2]}]({b[1]})\n\n*{b[2]}*")
        out.append("")
    return "\n".join(out)


def render_html(blocks, folder):
    esc = html.escape
    out = ["<!DOCTYPE html>", "<html><head><meta charset=\"utf-8\">",
           "<title>Compression analysis</title>",
           "<style>body{font-family:sans-serif;max-width:1500px;margin:1em auto;"
           "padding:0 1em}table{border-collapse:collapse;margin:0.5em 0}"
           "td,th{border:1px solid #bbb;padding:2px 6px;font-size:13px}"
           "th{background:#eee}img{max-width:100%}code{background:#f4f4f4}</style>",
           "</head><body>"]

    def inline(text):
        parts = str(text).split("`")
        return "".join(esc(p) if i % 2 == 0 else f"<code>{esc(p)}</code>"
                       for i, p in enumerate(parts))

    for b in blocks:
        if b[0] == "h":
            out.append(f"<h{b[1]}>{inline(b[2])}</h{b[1]}>")
        elif b[0] == "p":
            out.append(f"<p>{inline(b[1])}</p>")
        elif b[0] == "table":
            out.append("<table><tr>" + "".join(f"<th>{inline(h)}</th>" for h in b[1]) + "</tr>")
            for r in b[2]:
                out.append("<tr>" + "".join(f"<td>{inline(c)}</td>" for c in r) + "</tr>")
            out.append("</table>")
        elif b[0] == "img":
            try:
                with open(os.path.join(folder, b[1]), "rb") as f:
                    data = base64.b64encode(f.read()).decode("ascii")
                out.append(f"<figure><img alt=\"{esc(b[2])}\" "
                           f"src=\"data:image/png;base64,{data}\">"
                           f"<figcaption>{inline(b[2])}</figcaption></figure>")
            except OSError:
                out.append(f"<p>(figure {esc(b[1])} missing)</p>")
    out.append("</body></html>")
    return "\n".join(out) + "\n"


def write_text(path, text):
    """Write a text file atomically."""
    _atomic_write(path, False, lambda fh: fh.write(text))


def png_size(path):
    """(width, height) from a PNG's IHDR chunk."""
    with open(path, "rb") as f:
        head = f.read(24)
    if head[:8] != b"\x89PNG\r\n\x1a\n" or head[12:16] != b"IHDR":
        raise ValueError(f"{path}: not a PNG")
    return struct.unpack(">II", head[16:24])


# --------------------------------------------------------------------------
# Driver
# --------------------------------------------------------------------------

def _clean(obj):
    """JSON-safe copy: numpy scalars to Python, non-finite floats to None."""
    if isinstance(obj, dict):
        return {k: _clean(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_clean(v) for v in obj]
    if isinstance(obj, (np.floating, float)):
        v = float(obj)
        return v if math.isfinite(v) else None
    if isinstance(obj, np.integer):
        return int(obj)
    if isinstance(obj, np.bool_):
        return bool(obj)
    return obj


def analyze(outdir, reportdir=None, settings=None, configurations=True, log=print,
            draw=True):
    """Run the whole analysis; returns the fits.json content.  With
    draw=False no PNG is drawn (fits.json and the report only);
    configurations=False skips configurations.png only."""
    t0 = time.perf_counter()
    settings = dict(DEFAULT_SETTINGS, **(settings or {}))
    kind, runs, skipped, manifest = discover(outdir)
    reportdir = os.path.abspath(reportdir or os.path.join(outdir, "analysis"))
    os.makedirs(reportdir, exist_ok=True)
    runs.sort(key=lambda r: (r.crimp_key, r.seed is None, r.seed, r.name))
    names = [r.name for r in runs]
    if len(set(names)) != len(names):
        for r in runs:
            r.name = os.path.relpath(r.path, os.path.abspath(outdir))
    labels = [_label(r) for r in runs]
    if len(set(labels)) != len(labels):
        for r in runs:
            r.display = r.name
    per_run, used = {}, {}
    for r in runs:
        per_run[r.name], used[r.name] = analyze_run(r, settings)

    groups = {}
    for r in runs:
        groups.setdefault(r.crimp_key, []).append(r)
    crimps = []
    for key in sorted(groups):
        members = groups[key]
        crimps.append({
            "label": members[0].crimp_label,
            "bending_angle_deg": members[0].bending,
            "amplitude_deg": members[0].bending[1] if members[0].bending else None,
            "samples": [r.name for r in members],
            "seeds": [r.seed for r in members],
            "fits": {k: summarise(k, members, per_run, used, settings) for k in FIT_KEYS},
        })
    ensemble = {"samples": [r.name for r in runs],
                "fits": {k: summarise(k, runs, per_run, used, settings) for k in FIT_KEYS}}

    samples = []
    for r in runs:
        samples.append({
            "name": r.name, "path": r.path,
            "crimp": {"label": r.crimp_label, "bending_angle_deg": r.bending,
                      "amplitude_deg": r.bending[1] if r.bending else None},
            "seed": r.seed, "complete": bool(r.complete), "notes": r.notes,
            "parameters": run_parameters(r), "solver": solver_stats(r),
            "fits": per_run[r.name]})

    # ---- figures
    colours = crimp_colours(sorted(groups))
    order = {}
    for key, members in groups.items():
        for i, r in enumerate(sorted(members, key=lambda r: (r.seed is None, r.seed, r.name))):
            order[r.name] = i
    plots = {}
    figures = []

    def fig(name, caption, fn, *args):
        if not draw:
            return
        path = os.path.join(reportdir, name)
        fn(*args, path)
        plots[name] = dict(zip(("width", "height"), png_size(path)))
        figures.append((name, caption))

    fig("loading_curves.png", "Loading curves: load against strain, colour by crimp, "
        "line style by seed", plot_loading, runs, order, colours)
    fig("power_law.png", "Load against (phi - phi0)/phi0, log-log, with the 3/2 line "
        "(seed Fig. 8)", plot_power_law, runs, order, colours, per_run, settings)
    fig("van_wyk.png", "Load against phi^3 - phi0^3 (van Wyk, seed Fig. 7)", plot_van_wyk,
        runs, order, colours, per_run)
    fig("baudequin.png", "Load against eps* - eps, log-log, with the -3/2 line "
        "(seed Fig. 9)", plot_baudequin, runs, order, colours, per_run)
    fig("contacts.png", "Contact elements and contact zones against phi, log-log, with the "
        "2/3 line (seed Fig. 10)", plot_contacts, runs, order, colours, per_run)
    if draw and configurations:
        path = os.path.join(reportdir, "configurations.png")
        plot_configurations(runs, path, log)
        plots["configurations.png"] = dict(zip(("width", "height"), png_size(path)))
        figures.append(("configurations.png", "Initial and final configurations, rows by "
                        "crimp (seed Fig. 6)"))

    result = {
        "format": FORMAT, "format_version": FORMAT_VERSION,
        "generator": {"program": "scripts/analyze.py", "python": platform.python_version(),
                      "numpy": np.__version__, "scipy": scipy.__version__,
                      "matplotlib": matplotlib.__version__},
        "generated_utc": datetime.datetime.now(datetime.timezone.utc).strftime(
            "%Y-%m-%dT%H:%M:%SZ"),
        "input": os.path.abspath(outdir), "kind": kind,
        "study": ({k: v for k, v in manifest.items() if k != "samples"}
                  if isinstance(manifest, dict) else None),
        "settings": settings, "paper": PAPER,
        "samples": samples, "crimps": crimps, "ensemble": ensemble,
        "skipped": skipped, "plots": plots,
    }
    result = _clean(result)
    write_text(os.path.join(reportdir, "fits.json"), json.dumps(result, indent=2) + "\n")
    blocks = build_report(result, runs, figures)
    write_text(os.path.join(reportdir, "report.md"), render_markdown(blocks))
    write_text(os.path.join(reportdir, "report.html"), render_html(blocks, reportdir))
    log(f"analysed {len(runs)} run(s) ({len(crimps)} crimp(s)) in "
        f"{time.perf_counter() - t0:.1f} s: {reportdir}/fits.json, report.md, report.html, "
        f"{len(plots)} figures")
    return result


DEFAULT_SETTINGS = {"onset_fraction": 0.01, "from_strain": None, "split_strain": 0.85,
                    "baudequin_from_strain": 0.5, "contacts_split_strain": 0.5,
                    "min_points": 5}


def parse_args(argv):
    p = argparse.ArgumentParser(
        description="Fit the seed's power laws to compression runs and write fits.json, "
                    "figures and a report.")
    p.add_argument("outdir", help="a run folder (history.csv, case.resolved.yaml) or a study "
                                  "folder (study.json, or run folders below it)")
    p.add_argument("-o", "--output", help="report folder (default: OUTDIR/analysis)")
    p.add_argument("--onset", type=float, default=DEFAULT_SETTINGS["onset_fraction"],
                   help="fraction of the largest load (or count) where the fits start "
                        "(default 0.01)")
    p.add_argument("--from-strain", type=float, default=None,
                   help="lower strain bound of the load fits instead of --onset")
    p.add_argument("--split", type=float, default=DEFAULT_SETTINGS["split_strain"],
                   help="strain between the two power-law ranges (default 0.85)")
    p.add_argument("--baudequin-from", type=float,
                   default=DEFAULT_SETTINGS["baudequin_from_strain"],
                   help="lower strain bound of the Baudequin fits (default 0.5)")
    p.add_argument("--contacts-split", type=float,
                   default=DEFAULT_SETTINGS["contacts_split_strain"],
                   help="lower strain bound of the contacts_*_high fits (default 0.5)")
    p.add_argument("--min-points", type=int, default=DEFAULT_SETTINGS["min_points"],
                   help="fewest points of a two-parameter fit (default 5, at least 3)")
    p.add_argument("--no-configurations", action="store_true",
                   help="skip configurations.png (the slowest figure)")
    p.add_argument("-q", "--quiet", action="store_true", help="only errors")
    a = p.parse_args(argv)
    if not 0.0 < a.onset < 1.0:
        p.error("--onset must be in (0, 1)")
    if not 0.0 < a.split < 1.0:
        p.error("--split must be in (0, 1)")
    if not 0.0 <= a.baudequin_from < 1.0:
        p.error("--baudequin-from must be in [0, 1)")
    if not 0.0 <= a.contacts_split < 1.0:
        p.error("--contacts-split must be in [0, 1)")
    if a.from_strain is not None and not 0.0 <= a.from_strain < a.split:
        p.error("--from-strain must be in [0, split)")
    if a.min_points < 3:
        p.error("--min-points must be at least 3")
    return a


def main(argv=None):
    a = parse_args(sys.argv[1:] if argv is None else argv)
    settings = {"onset_fraction": a.onset, "from_strain": a.from_strain,
                "split_strain": a.split, "baudequin_from_strain": a.baudequin_from,
                "contacts_split_strain": a.contacts_split, "min_points": a.min_points}
    log = (lambda m: None) if a.quiet else (lambda m: print(f"analyze: {m}"))
    try:
        analyze(a.outdir, a.output, settings, not a.no_configurations, log)
    except AnalysisError as e:
        print(f"analyze: error: {e}", file=sys.stderr)
        return 2
    except OSError as e:
        print(f"analyze: error: {e}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
