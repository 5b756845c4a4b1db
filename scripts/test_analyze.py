#!/usr/bin/env python3
"""Tests of scripts/analyze.py on synthetic compression histories.

The histories follow laws with known exponents (plus a small log-normal
noise from a fixed random seed); the fits must recover them within three of
their standard errors, and the standard errors must be small.  Also: fits
with too few points are null with a reason, points with a non-positive load
are left out and counted, a study of 2 crimps x 2 seeds gives per-crimp and
ensemble entries, the figures are PNGs of the documented pixel sizes, and a
folder that is not a run exits 2.

Usage: python3 scripts/test_analyze.py [-v]   (unittest; a few seconds)
"""

import json
import math
import os
import shutil
import struct
import subprocess
import sys
import tempfile
import time
import unittest

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
SCRIPT = os.path.join(HERE, "analyze.py")
sys.path.insert(0, HERE)
import analyze  # noqa: E402

import matplotlib  # noqa: E402

matplotlib.use("Agg")
import matplotlib.image as mimage  # noqa: E402

PHI0 = 0.02
SPLIT = 0.85
X85 = SPLIT / (1.0 - SPLIT)

CASE_TEMPLATE = """# entangle 0.1.0: the case as run, every default filled in
material:
  young_modulus: 10000
  poisson_ratio: 0.3
sample:
  box: [1, 1, 1]
  radius: 0.015
  volume_fraction: 0.02
  segment_length: [0.05, 0.15]
  torsion_angle_deg: [0, 360]
  bending_angle_deg: [0, {crimp}]
  seed: {seed}
  clearance: 0.1
  min_curvature_radius: 1
  min_fibre_length: 3
  max_attempts: 30
  element_length: 3
  near_distance: 1
boundary:
  - {{fibre: 0, end: start, fix: [all]}}
loading:
  increments: 200
  min_step: 1e-06
  max_iterations: 25
  residual_tolerance: 1e-08
  energy_tolerance: 1e-16
  line_search: false
  easy_iterations: 4
  growth: 1.5
output:
  directory: out/x
  every: 5
compression:
  axis: z
  strain: {target}
  lateral: confined
  stabilization: 0.1
contact:
  enabled: true
  friction: 0.2
  max_penetration: 0.05
"""

HEADER = ("increment,load_factor,strain,box_height,volume_fraction,volume_fraction_actual,"
          "force,stress,newton_iterations,residual,active_contacts,contact_zones,"
          "max_penetration,friction_dissipation,contact_rebuild_energy,stabilization_energy,"
          "elastic_energy,external_work,cutbacks,wall_time")


def strain_grid(end=0.9, n=300, start=0.003):
    return np.linspace(start, end, n)


def noise(rng, n, sigma):
    return np.exp(sigma * rng.standard_normal(n))


def law_power(eps, a=2.0e-3):
    """F = a x^1.5 up to 85%, continued with exponent 5 beyond."""
    x = eps / (1.0 - eps)
    return np.where(eps <= SPLIT, a * x ** 1.5, a * X85 ** 1.5 * (x / X85) ** 5.0)


def law_baudequin(eps, b=1.0e-4, eps_star=0.96):
    return b * (eps_star - eps) ** -1.5


def law_van_wyk(eps, k=3.0):
    phi = PHI0 / (1.0 - eps)
    return k * (phi ** 3 - PHI0 ** 3)


def contacts(eps, rng, c=2.0e4, m=2.0 / 3.0, start=0.05, sigma=0.01, knee=None, m_low=None):
    """C phi^m, zero before `start`, rounded to integers.  With `knee` (a
    strain), the count grows as phi^m_low before it and joins C phi^m there:
    the network forming, then densifying."""
    phi = PHI0 / (1.0 - eps)
    law = c * phi ** m
    if knee is not None:
        phi_k = PHI0 / (1.0 - knee)
        law = np.where(eps < knee, c * phi_k ** m * (phi / phi_k) ** m_low, law)
    n = np.round(law * noise(rng, len(eps), sigma))
    return np.where(eps < start, 0.0, n)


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


def write_run(folder, eps, force, rng, crimp=90, seed=1, target=0.9, exit_status=0,
              zones_exponent=0.8, with_geometry=True, contacts_knee=None):
    """A run folder as `entangle run` writes it (the files the analysis reads)."""
    os.makedirs(folder, exist_ok=True)
    n = len(eps)
    phi = PHI0 / (1.0 - eps)
    if contacts_knee is None:
        active = contacts(eps, rng)
        zones = contacts(eps, rng, c=5.0e3, m=zones_exponent)
    else:
        active = contacts(eps, rng, knee=contacts_knee, m_low=2.5)
        zones = contacts(eps, rng, c=5.0e3, m=zones_exponent, knee=contacts_knee, m_low=2.0)
    work = np.cumsum(np.abs(force)) * 1e-3
    with open(os.path.join(folder, "history.csv"), "w") as f:
        f.write(HEADER + "\n")
        for i in range(n):
            f.write(",".join(repr(float(v)) for v in (
                i + 1, eps[i] / target, eps[i], 1.0 - eps[i], phi[i], phi[i] * 1.0001,
                force[i], force[i], 5 + i % 3, 1e-13, active[i], zones[i], 0.01 + 1e-4 * i,
                0.3 * work[i], 0.2 * work[i], 0.1 * work[i], 0.5 * work[i], work[i],
                i % 7 == 0,
                0.5 * (i + 1))) + "\n")
    with open(os.path.join(folder, "case.resolved.yaml"), "w") as f:
        f.write(CASE_TEMPLATE.format(crimp=crimp, seed=seed, target=target))
    meta = {"program": "entangle", "version": "0.1.0", "threads": 2, "wall_time_s": 0.5 * n,
            "exit_status": exit_status, "increments": n,
            "message": "" if exit_status == 0 else "stopped", "fibres": 3}
    with open(os.path.join(folder, "metadata.json"), "w") as f:
        json.dump(meta, f)
    if not with_geometry:
        return
    curves = [helix([0.5, 0.5, 0.5], [1, 0, 0], 0.12, 0.2, 3.0, 60),
              helix([0.3, 0.6, 0.4], [0, 1, 0], 0.08, 0.15, 3.0, 50),
              np.linspace([0.05, 0.1, 0.1], [0.95, 0.9, 0.7], 12)]
    fibres = [{"id": i, "radius": 0.015, "elements": len(c) - 1,
               "points": np.clip(c, 0.0, 1.0).round(6).tolist()} for i, c in enumerate(curves)]
    sample = {"format": "entangle-sample", "format_version": 1, "box": [1, 1, 1],
              "seed": seed, "parameters": {"bending_angle_deg": [0, crimp]},
              "fibres": fibres, "pairs": []}
    with open(os.path.join(folder, "sample.json"), "w") as f:
        json.dump(sample, f)
    with open(os.path.join(folder, "nodes.csv"), "w") as f:
        f.write("fibre,node,s,x,y,z\n")
        for i, c in enumerate(curves):
            for j, p in enumerate(np.clip(c[::3], 0.0, 1.0)):
                f.write(f"{i},{j},{0.01 * j},{p[0]},{p[1]},{p[2] * (1 - eps[-1])}\n")


def png_size(path):
    with open(path, "rb") as f:
        head = f.read(24)
    assert head[:8] == b"\x89PNG\r\n\x1a\n", f"{path}: not a PNG"
    return struct.unpack(">II", head[16:24])


def quiet(_msg):
    pass


SETTINGS = dict(analyze.DEFAULT_SETTINGS)


class Fits(unittest.TestCase):
    """Known exponents are recovered within three standard errors."""

    @classmethod
    def setUpClass(cls):
        cls.tmp = tempfile.mkdtemp(prefix="test_analyze-")
        rng = np.random.default_rng(12345)
        eps = strain_grid()
        cls.eps = eps
        force = law_power(eps) * noise(rng, len(eps), 0.03)
        # three non-positive loads inside the low range: left out and counted
        cls.bad = [120, 150, 151]
        force[cls.bad[0]] = -1e-9
        force[cls.bad[1]] = 0.0
        force[cls.bad[2]] = -3e-7
        cls.force = force
        write_run(os.path.join(cls.tmp, "power"), eps, force, rng)
        cls.power = analyze.analyze(os.path.join(cls.tmp, "power"),
                                    os.path.join(cls.tmp, "power_out"), SETTINGS, False, quiet,
                                    draw=False)
        write_run(os.path.join(cls.tmp, "baud"), eps,
                  law_baudequin(eps) * noise(rng, len(eps), 0.02), rng)
        cls.baud = analyze.analyze(os.path.join(cls.tmp, "baud"),
                                   os.path.join(cls.tmp, "baud_out"), SETTINGS, False, quiet,
                                    draw=False)
        write_run(os.path.join(cls.tmp, "knee"), eps, force, rng, contacts_knee=0.5)
        cls.knee = analyze.analyze(os.path.join(cls.tmp, "knee"),
                                   os.path.join(cls.tmp, "knee_out"), SETTINGS, False, quiet,
                                   draw=False)
        write_run(os.path.join(cls.tmp, "vw"), eps,
                  law_van_wyk(eps) * noise(rng, len(eps), 0.02), rng)
        cls.vw = analyze.analyze(os.path.join(cls.tmp, "vw"),
                                 os.path.join(cls.tmp, "vw_out"), SETTINGS, False, quiet,
                                    draw=False)

    @classmethod
    def tearDownClass(cls):
        shutil.rmtree(cls.tmp, ignore_errors=True)

    def assert_recovered(self, fit, value, what="exponent", max_stderr=None):
        self.assertIsNone(fit["reason"])
        got, se = fit[what], fit[f"{what}_stderr"]
        self.assertIsNotNone(se)
        self.assertLessEqual(abs(got - value), 3.0 * se,
                             f"{fit['law']}: {what} {got} +- {se}, expected {value}")
        if max_stderr is not None:
            self.assertLess(se, max_stderr, f"{fit['law']}: stderr {se} too large")

    def test_power_law_low(self):
        fit = self.power["samples"][0]["fits"]["power_law_low"]
        self.assert_recovered(fit, 1.5, max_stderr=0.01)
        self.assertLessEqual(abs(math.log(fit["prefactor"] / 2.0e-3)),
                             3.0 * fit["prefactor_stderr"] / fit["prefactor"])
        # the range: from the onset (1% of the largest load up to 85%) to 85%
        eps, F = self.eps, self.force
        window = eps <= SPLIT
        onset = eps[np.nonzero(window & (F >= 0.01 * F[window].max()))[0][0]]
        self.assertAlmostEqual(fit["range"]["strain"][0], onset, places=12)
        self.assertLessEqual(fit["range"]["strain"][1], SPLIT)
        self.assertGreater(fit["range"]["strain"][1], SPLIT - 0.01)
        inside = window & (eps >= onset)
        self.assertEqual(fit["excluded_nonpositive"], 3)
        self.assertEqual(fit["points"], int(inside.sum()) - 3)
        self.assertIn("within 2 stderr", fit["agreement"])

    def test_power_law_high(self):
        fit = self.power["samples"][0]["fits"]["power_law_high"]
        self.assert_recovered(fit, 5.0, max_stderr=0.2)
        self.assertGreaterEqual(fit["range"]["strain"][0], SPLIT)
        self.assertEqual(fit["points"], int((self.eps >= SPLIT).sum()))

    def test_low_and_high_differ(self):
        f = self.power["samples"][0]["fits"]
        self.assertGreater(f["power_law_high"]["exponent"] - f["power_law_low"]["exponent"], 3.0)

    def test_baudequin(self):
        fits = self.baud["samples"][0]["fits"]
        fixed, free = fits["baudequin_fixed"], fits["baudequin_free"]
        self.assert_recovered(fixed, 0.96, "eps_star", max_stderr=0.01)
        self.assertEqual(fixed["exponent"], -1.5)
        self.assertTrue(fixed["exponent_fixed"])
        self.assertGreaterEqual(fixed["range"]["strain"][0], 0.5)
        self.assert_recovered(free, 0.96, "eps_star", max_stderr=0.02)
        self.assert_recovered(free, -1.5, "exponent", max_stderr=0.2)
        self.assertFalse(free["exponent_fixed"])

    def test_baudequin_rejects_a_power_law(self):
        # the x^1.5 curve is no (0.96 - eps)^-1.5 law: the fit does not find 0.96
        fit = self.power["samples"][0]["fits"]["baudequin_fixed"]
        self.assertIsNone(fit["reason"])
        self.assertNotIn("within 2 stderr", fit["agreement"])

    def test_van_wyk(self):
        fit = self.vw["samples"][0]["fits"]["van_wyk"]
        self.assert_recovered(fit, 1.0, max_stderr=0.01)
        self.assertAlmostEqual(fit["reference"]["exponent"], 1.0)
        self.assertLessEqual(abs(math.log(fit["reference"]["prefactor"] / 3.0)), 0.01)
        # the x^1.5 law on the van Wyk data is off
        self.assertNotIn("within 2 stderr",
                         self.vw["samples"][0]["fits"]["power_law_low"]["agreement"])

    def test_contacts(self):
        fits = self.power["samples"][0]["fits"]
        self.assert_recovered(fits["contacts_elements"], 2.0 / 3.0, max_stderr=0.01)
        self.assert_recovered(fits["contacts_zones"], 0.8, max_stderr=0.01)
        # the zeros before strain 0.05 are before the onset, not in the range
        self.assertGreaterEqual(fits["contacts_elements"]["range"]["strain"][0], 0.05)
        self.assertEqual(fits["contacts_elements"]["excluded_nonpositive"], 0)
        # one law throughout: the fit from strain 0.5 finds it too
        self.assert_recovered(fits["contacts_elements_high"], 2.0 / 3.0, max_stderr=0.02)
        self.assert_recovered(fits["contacts_zones_high"], 0.8, max_stderr=0.02)

    def test_contacts_of_a_network_forming_then_densifying(self):
        # phi^2.5 (zones phi^2) up to strain 0.5, phi^(2/3) (zones phi^0.8) beyond
        fits = self.knee["samples"][0]["fits"]
        for key, dense in (("contacts_elements", 2.0 / 3.0), ("contacts_zones", 0.8)):
            high = fits[key + "_high"]
            self.assert_recovered(high, dense, max_stderr=0.02)
            self.assertAlmostEqual(high["range"]["strain"][0],
                                   self.eps[self.eps >= 0.5].min(), places=12)
            self.assertEqual(high["points"], int((self.eps >= 0.5).sum()))
            # the fit from the onset mixes the two laws and is steeper
            self.assertGreater(fits[key]["exponent"], dense + 0.3)

    def test_single_run_summaries(self):
        self.assertEqual(self.power["kind"], "run")
        self.assertEqual(len(self.power["crimps"]), 1)
        e = self.power["ensemble"]["fits"]["power_law_low"]
        f = self.power["samples"][0]["fits"]["power_law_low"]
        self.assertEqual(e["fitted"], 1)
        self.assertAlmostEqual(e["exponent_mean"], f["exponent"], places=12)
        self.assertIsNone(e["exponent_std"])
        self.assertAlmostEqual(e["pooled"]["exponent"], f["exponent"], places=10)

    def test_solver_stats(self):
        v = self.power["samples"][0]["solver"]
        n = len(self.eps)
        self.assertEqual(v["increments"], n)
        self.assertEqual(v["newton_iterations"], sum(5 + i % 3 for i in range(n)))
        self.assertEqual(v["cutbacks"], sum(1 for i in range(n) if i % 7 == 0))
        self.assertAlmostEqual(v["stabilization_fraction"], 0.1, places=12)
        self.assertAlmostEqual(v["work_balance"], 0.9, places=12)  # 0.5 + 0.3 + 0.1
        self.assertAlmostEqual(v["contact_rebuild_fraction"], 0.2, places=12)
        self.assertAlmostEqual(v["max_penetration"], 0.01 + 1e-4 * (n - 1), places=12)
        self.assertEqual(v["wall_time_s"], 0.5 * n)


    def test_energy_losses(self):
        # write_run stores and dissipates 0.9 of the work at every row (elastic 0.5, friction
        # 0.3, stabilization 0.1) and its work grows by |force| 1e-3 an increment: each
        # increment loses a tenth of its own work, its rebuilds add a fifth of it
        e = self.power["samples"][0]["solver"]["energy_losses"]
        dw = np.abs(self.force)
        self.assertAlmostEqual(e["net_loss_fraction"], 0.1, places=12)
        fell = self.force < np.concatenate([[0.0], self.force[:-1]])
        self.assertGreater(fell.sum(), 0)  # the noise and the three non-positive loads
        self.assertEqual(e["increments_where_load_fell"], int(fell.sum()))
        self.assertAlmostEqual(e["loss_where_load_fell_fraction"],
                               0.1 * dw[fell].sum() / dw.sum(), places=12)
        k = int(np.argmax(dw))
        big = e["largest_loss"]
        self.assertEqual(big["increment"], k + 1)
        self.assertAlmostEqual(big["strain"], self.eps[k], places=12)
        self.assertAlmostEqual(big["work_fraction"], dw[k] / dw.sum(), places=12)
        self.assertAlmostEqual(big["loss_fraction"], 0.1 * dw[k] / dw.sum(), places=12)
        self.assertAlmostEqual(big["rebuild_fraction"], 0.2 * dw[k] / dw.sum(), places=12)
        self.assertAlmostEqual(big["force_after"], self.force[k], places=12)
        self.assertAlmostEqual(e["largest_increment_work_fraction"], dw[k] / dw.sum(),
                               places=12)

    def test_energy_losses_find_the_largest_loss(self):
        # a loss of a hundredth of the work at an early row (small work, the load not the
        # largest): the largest loss is there, and it adds to the net loss
        run = self.power_run()
        h = run.history
        j = 10
        w = h["external_work"][-1]
        h["elastic_energy"][j:] -= 0.01 * w
        e = analyze.energy_losses(run)
        big = e["largest_loss"]
        dw = np.abs(self.force)
        self.assertEqual(big["increment"], j + 1)
        self.assertAlmostEqual(big["loss_fraction"], 0.01 + 0.1 * dw[j] / dw.sum(), places=12)
        self.assertAlmostEqual(big["force_before"], self.force[j - 1], places=12)
        self.assertAlmostEqual(big["force_after"], self.force[j], places=12)
        self.assertAlmostEqual(e["net_loss_fraction"], 0.11, places=12)
        fell = self.force[j] < self.force[j - 1]
        self.assertAlmostEqual(e["loss_where_load_fell_fraction"],
                               0.1 * dw[self.force < np.concatenate([[0.0], self.force[:-1]])]
                               .sum() / dw.sum() + (0.01 if fell else 0.0), places=12)

    def test_energy_losses_need_the_energy_columns(self):
        run = self.power_run()
        del run.history["friction_dissipation"]
        self.assertIsNone(analyze.energy_losses(run))

    def power_run(self):
        return analyze.Run(os.path.join(self.tmp, "power"), "power")


class Pooling(unittest.TestCase):
    """The pooled fit has one prefactor per sample: samples on different parts
    of the curve with prefactors 100 apart still give the common exponent
    (one line through all the points would not)."""

    def test_common_exponent_separate_prefactors(self):
        rng = np.random.default_rng(5)
        x1 = np.geomspace(0.1, 1.0, 60)
        x2 = np.geomspace(1.0, 10.0, 60)
        y1 = 1.0 * x1 ** 1.5 * noise(rng, 60, 0.02)
        y2 = 0.01 * x2 ** 1.5 * noise(rng, 60, 0.02)
        pieces = [(np.log(x1), np.log(y1)), (np.log(x2), np.log(y2))]
        fit = analyze.pooled_fit("power_law_low", pieces, SETTINGS)
        self.assertLessEqual(abs(fit["exponent"] - 1.5), 3.0 * fit["exponent_stderr"])
        self.assertLess(fit["exponent_stderr"], 0.01)
        self.assertLess(abs(math.log(fit["prefactors"][1] / 0.01)), 0.03)
        naive = np.polyfit(np.log(np.concatenate([x1, x2])),
                           np.log(np.concatenate([y1, y2])), 1)[0]
        self.assertGreater(abs(naive - 1.5), 0.5)

    def test_baudequin_common_eps_star(self):
        rng = np.random.default_rng(6)
        e = np.linspace(0.5, 0.9, 80)
        pieces = [(e, np.log(law_baudequin(e, b) * noise(rng, 80, 0.02))) for b in (1e-4, 5e-3)]
        fit = analyze.pooled_fit("baudequin_fixed", pieces, SETTINGS)
        self.assertLessEqual(abs(fit["eps_star"] - 0.96), 3.0 * fit["eps_star_stderr"])
        self.assertLess(fit["eps_star_stderr"], 0.01)
        self.assertEqual(len(fit["prefactors"]), 2)


class ShortRuns(unittest.TestCase):
    """Runs that stop early: what can be fitted is, the rest is null with a reason."""

    def setUp(self):
        self.tmp = tempfile.mkdtemp(prefix="test_analyze-")

    def tearDown(self):
        shutil.rmtree(self.tmp, ignore_errors=True)

    def test_too_few_points(self):
        rng = np.random.default_rng(1)
        eps = np.array([0.01, 0.02, 0.03, 0.04])
        write_run(os.path.join(self.tmp, "r"), eps, law_power(eps), rng, exit_status=3,
                  with_geometry=False)
        res = analyze.analyze(os.path.join(self.tmp, "r"), None, SETTINGS, True, quiet)
        fits = res["samples"][0]["fits"]
        self.assertFalse(res["samples"][0]["complete"])
        for key in analyze.FIT_KEYS:
            self.assertIsNone(fits[key]["exponent"], key)
            self.assertTrue(fits[key]["reason"], key)
        self.assertIn("fewer than 5", fits["power_law_low"]["reason"])
        self.assertIn("not beyond 0.85", fits["power_law_high"]["reason"])
        self.assertIn("not beyond 0.5", fits["baudequin_fixed"]["reason"])
        self.assertIsNone(res["ensemble"]["fits"]["power_law_low"]["exponent_mean"])
        self.assertIn("reason", res["ensemble"]["fits"]["power_law_low"])
        # default report folder, every figure written even without geometry
        out = os.path.join(self.tmp, "r", "analysis")
        for name in ("fits.json", "report.md", "report.html", "configurations.png"):
            self.assertTrue(os.path.isfile(os.path.join(out, name)), name)

    def test_run_that_stops_at_half(self):
        rng = np.random.default_rng(2)
        eps = strain_grid(end=0.5, n=150)
        write_run(os.path.join(self.tmp, "r"), eps, law_power(eps) * noise(rng, 150, 0.02),
                  rng, exit_status=3, with_geometry=False)
        res = analyze.analyze(os.path.join(self.tmp, "r"), os.path.join(self.tmp, "o"),
                              SETTINGS, False, quiet, draw=False)
        s = res["samples"][0]
        fit = s["fits"]["power_law_low"]
        self.assertIsNone(fit["reason"])
        self.assertAlmostEqual(fit["range"]["strain"][1], 0.5, places=12)
        self.assertEqual(fit["requested_strain"][1], SPLIT)
        self.assertTrue(any("before 0.85" in n for n in fit["notes"]))
        self.assertTrue(any("reached strain 0.5" in n for n in s["notes"]))
        self.assertIsNone(s["fits"]["power_law_high"]["exponent"])
        self.assertFalse(s["complete"])


class Study(unittest.TestCase):
    """2 crimps x 2 seeds: per-sample, per-crimp and ensemble entries, figures, report."""

    @classmethod
    def setUpClass(cls):
        cls.tmp = tempfile.mkdtemp(prefix="test_analyze-")
        cls.study = os.path.join(cls.tmp, "study")
        rng = np.random.default_rng(777)
        eps = strain_grid()
        entries = []
        for crimp, amp in ((60, 1.0e-3), (120, 3.0e-3)):
            for seed in (1, 2):
                name = f"crimp{crimp}_seed{seed}"
                force = law_power(eps, a=amp * (1 + 0.1 * seed)) * noise(rng, len(eps), 0.03)
                write_run(os.path.join(cls.study, "samples", name), eps, force, rng,
                          crimp=crimp, seed=seed)
                entries.append({"name": name, "path": f"samples/{name}",
                                "crimp_deg": crimp, "seed": seed})
        cls.entries = entries
        with open(os.path.join(cls.study, "study.json"), "w") as f:
            json.dump({"format": "entangle-study", "format_version": 1, "name": "test",
                       "samples": entries}, f)
        t0 = time.perf_counter()
        cls.proc = subprocess.run([sys.executable, SCRIPT, cls.study], capture_output=True,
                                  text=True, timeout=120)
        cls.elapsed = time.perf_counter() - t0
        cls.out = os.path.join(cls.study, "analysis")
        with open(os.path.join(cls.out, "fits.json")) as f:
            cls.res = json.load(f)

    @classmethod
    def tearDownClass(cls):
        shutil.rmtree(cls.tmp, ignore_errors=True)

    def test_exit_and_time(self):
        self.assertEqual(self.proc.returncode, 0, self.proc.stderr)
        self.assertLess(self.elapsed, 60.0)

    def test_groups(self):
        res = self.res
        self.assertEqual(res["kind"], "study")
        self.assertEqual(len(res["samples"]), 4)
        self.assertEqual([g["amplitude_deg"] for g in res["crimps"]], [60, 120])
        for g in res["crimps"]:
            self.assertEqual(sorted(g["seeds"]), [1, 2])
            self.assertEqual(len(g["samples"]), 2)
        self.assertEqual(len(res["ensemble"]["samples"]), 4)
        self.assertEqual(res["study"]["name"], "test")

    def test_mean_spread_and_pooled(self):
        res = self.res
        by_name = {s["name"]: s for s in res["samples"]}
        for g in res["crimps"] + [res["ensemble"]]:
            v = np.array([by_name[n]["fits"]["power_law_low"]["exponent"]
                          for n in g["samples"]])
            summary = g["fits"]["power_law_low"]
            self.assertAlmostEqual(summary["exponent_mean"], v.mean(), places=12)
            self.assertAlmostEqual(summary["exponent_std"], v.std(ddof=1), places=12)
            self.assertAlmostEqual(summary["exponent_sem"], v.std(ddof=1) / math.sqrt(len(v)),
                                   places=12)
            pooled = summary["pooled"]
            self.assertEqual(pooled["points"],
                             sum(by_name[n]["fits"]["power_law_low"]["points"]
                                 for n in g["samples"]))
            self.assertLessEqual(abs(pooled["exponent"] - 1.5), 3.0 * pooled["exponent_stderr"])
            self.assertLess(abs(summary["exponent_mean"] - 1.5), 0.02)
        for s in res["samples"]:
            self.assert_schema_fits(s["fits"])

    def test_pooled_prefactors(self):
        # one prefactor per sample, as fitted on each alone (a common exponent)
        by_name = {s["name"]: s for s in self.res["samples"]}
        for g in self.res["crimps"]:
            pooled = g["fits"]["power_law_low"]["pooled"]
            own = [by_name[n]["fits"]["power_law_low"]["prefactor"] for n in g["samples"]]
            self.assertEqual(len(pooled["prefactors"]), 2)
            for a, b in zip(pooled["prefactors"], own):
                self.assertLess(abs(math.log(a / b)), 0.03)

    def assert_schema_fits(self, fits):
        self.assertEqual(set(fits), set(analyze.FIT_KEYS))
        for key, f in fits.items():
            for k in ("law", "exponent", "exponent_stderr", "prefactor", "range", "points",
                      "reason", "excluded_nonpositive", "requested_strain", "notes"):
                self.assertIn(k, f, f"{key}: {k}")
            if f["reason"] is None:
                self.assertEqual(len(f["range"]["strain"]), 2)
                self.assertEqual(len(f["range"]["x"]), 2)
                self.assertGreater(f["points"], 0)
                self.assertIsInstance(f["exponent"], float)
            if key.startswith("baudequin"):
                self.assertIn("eps_star", f)
                self.assertIn("eps_star_stderr", f)

    def test_schema(self):
        res = self.res
        for k in ("format", "format_version", "generator", "input", "kind", "settings",
                  "paper", "samples", "crimps", "ensemble", "skipped", "plots"):
            self.assertIn(k, res)
        self.assertEqual(res["format"], "entangle-analysis")
        self.assertEqual(res["format_version"], 1)
        for s in res["samples"]:
            for k in ("name", "path", "crimp", "seed", "complete", "notes", "parameters",
                      "solver", "fits"):
                self.assertIn(k, s)
        for g in res["crimps"] + [res["ensemble"]]:
            for key in analyze.FIT_KEYS:
                summary = g["fits"][key]
                for k in ("law", "samples", "fitted", "values", "exponent_mean",
                          "exponent_std", "exponent_sem", "pooled", "agreement"):
                    self.assertIn(k, summary, f"{key}: {k}")

    def test_figures(self):
        expected = {"loading_curves.png": (1400, 600), "power_law.png": (1000, 700),
                    "van_wyk.png": (1400, 600), "baudequin.png": (1000, 700),
                    "contacts.png": (1400, 600),
                    # 2 crimps (rows) x 2 seeds x (initial, final): 4 panels of 320 px
                    "configurations.png": (4 * 320, 2 * 320 + 60)}
        self.assertEqual(set(self.res["plots"]), set(expected))
        for name, size in expected.items():
            path = os.path.join(self.out, name)
            self.assertTrue(os.path.isfile(path), name)
            self.assertEqual(png_size(path), size, name)
            self.assertEqual(tuple(self.res["plots"][name].values()), size, name)
            self.assertGreater(os.path.getsize(path), 10_000, name)
            img = mimage.imread(path)[..., :3]
            self.assertEqual(img.shape[:2], (size[1], size[0]))
            # drawn on: a good share of pixels differs from the white background
            inked = float((img.min(axis=2) < 0.9).mean())
            self.assertGreater(inked, 0.01, f"{name}: {inked:.4f} of the pixels drawn")

    def test_report(self):
        with open(os.path.join(self.out, "report.md")) as f:
            md = f.read()
        with open(os.path.join(self.out, "report.html")) as f:
            page = f.read()
        self.assertIn("| power_law_low |", md)
        self.assertIn("3/2", md)
        self.assertIn("about 5", md)
        self.assertIn("eps* 0.96", md)
        self.assertIn("2/3", md)
        self.assertIn("Run times and solver", md)
        self.assertIn("Where the work balance goes", md)
        self.assertEqual(page.count("src=\"data:image/png;base64,"), 6)
        self.assertNotIn("src=\"power_law.png\"", page)
        for e in self.entries:
            self.assertIn(e["name"], md)

    def test_discovery_without_manifest_and_missing_runs(self):
        # the same folders without study.json: found by walking, same groups
        other = os.path.join(self.tmp, "walk")
        shutil.copytree(os.path.join(self.study, "samples"), os.path.join(other, "samples"))
        res = analyze.analyze(other, None, SETTINGS, False, quiet, draw=False)
        self.assertEqual(res["kind"], "study")
        self.assertEqual(sorted(s["name"] for s in res["samples"]),
                         sorted(e["name"] for e in self.entries))
        self.assertEqual([len(g["samples"]) for g in res["crimps"]], [2, 2])
        # a manifest entry whose run is not there yet: skipped, with the reason
        with open(os.path.join(other, "study.json"), "w") as f:
            json.dump({"format": "entangle-study", "format_version": 1,
                       "samples": self.entries + [{"name": "later", "path": "samples/later",
                                                   "crimp_deg": 90, "seed": 3}]}, f)
        res = analyze.analyze(other, None, SETTINGS, False, quiet, draw=False)
        self.assertEqual(len(res["samples"]), 4)
        self.assertEqual(len(res["skipped"]), 1)
        self.assertEqual(res["skipped"][0]["name"], "later")
        self.assertIn("not run yet", res["skipped"][0]["reason"])


class Errors(unittest.TestCase):
    """A folder that is not a run or a study: exit 2, one line naming it."""

    def setUp(self):
        self.tmp = tempfile.mkdtemp(prefix="test_analyze-")

    def tearDown(self):
        shutil.rmtree(self.tmp, ignore_errors=True)

    def run_script(self, *args):
        return subprocess.run([sys.executable, SCRIPT, *args], capture_output=True, text=True,
                              timeout=60)

    def assert_input_error(self, p, needle):
        lines = [ln for ln in p.stderr.splitlines() if ln.strip()]
        self.assertEqual(p.returncode, 2, p.stderr)
        self.assertEqual(len(lines), 1, p.stderr)
        self.assertIn(needle, lines[0])

    def test_empty_folder(self):
        folder = os.path.join(self.tmp, "empty")
        os.makedirs(folder)
        p = self.run_script(folder)
        self.assert_input_error(p, "not a run folder")
        self.assertFalse(os.path.exists(os.path.join(folder, "analysis")))

    def test_missing_folder(self):
        self.assert_input_error(self.run_script(os.path.join(self.tmp, "nope")),
                                "no such folder")

    def test_a_file(self):
        path = os.path.join(self.tmp, "history.csv")
        with open(path, "w") as f:
            f.write("strain\n")
        self.assert_input_error(self.run_script(path), "not a folder")

    def test_not_a_compression_run(self):
        folder = os.path.join(self.tmp, "cantilever")
        os.makedirs(folder)
        with open(os.path.join(folder, "history.csv"), "w") as f:
            f.write("increment,load_factor,newton_iterations,residual\n1,1,3,1e-9\n")
        with open(os.path.join(folder, "case.resolved.yaml"), "w") as f:
            f.write("material:\n  young_modulus: 1\n")
        self.assert_input_error(self.run_script(folder), "no column")


class CaseReader(unittest.TestCase):
    def test_resolved_yaml(self):
        with tempfile.TemporaryDirectory() as tmp:
            path = os.path.join(tmp, "case.resolved.yaml")
            with open(path, "w") as f:
                f.write(CASE_TEMPLATE.format(crimp=120, seed=7, target=0.9))
            c = analyze.read_case(path)
        self.assertEqual(c["sample"]["bending_angle_deg"], [0, 120])
        self.assertEqual(c["sample"]["seed"], 7)
        self.assertEqual(c["sample"]["box"], [1, 1, 1])
        self.assertEqual(c["compression"]["strain"], 0.9)
        self.assertEqual(c["compression"]["axis"], "z")
        self.assertEqual(c["contact"]["friction"], 0.2)
        self.assertIs(c["contact"]["enabled"], True)
        self.assertEqual(c["loading"]["min_step"], 1e-6)
        self.assertIs(c["loading"]["line_search"], False)
        self.assertNotIn("fibre", c.get("boundary") or {})


if __name__ == "__main__":
    unittest.main()
