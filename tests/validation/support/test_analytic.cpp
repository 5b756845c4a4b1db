/// @file
/// Checks of the analytic references in analytic.hpp against published data and against
/// computations independent of the code under test (a second shooting solver, the C++17
/// special functions, identities of the elliptic integrals), so that a wrong reference cannot
/// silently validate a wrong element.

#include "validation/support/analytic.hpp"

#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <numbers>
#include <stdexcept>

namespace {

namespace ref = entangle::reference;
constexpr double kPi = std::numbers::pi;

// ---------------------------------------------------------------------------------------------
// Elliptic integrals
// ---------------------------------------------------------------------------------------------

TEST(EllipticIntegrals, KnownValues) {
  EXPECT_DOUBLE_EQ(ref::elliptic_k(0.0), kPi / 2.0);
  EXPECT_DOUBLE_EQ(ref::elliptic_e(0.0), kPi / 2.0);
  // Values at m = 1/2 to 17 digits (DLMF 19.20; K(1/2) = Gamma(1/4)^2 / (4 sqrt(pi))).
  EXPECT_NEAR(ref::elliptic_k(0.5), 1.8540746773013719, 1e-14 * 1.8540746773013719);
  EXPECT_NEAR(ref::elliptic_e(0.5), 1.3506438810476755, 1e-14 * 1.3506438810476755);
  const double gamma_quarter = std::tgamma(0.25);
  EXPECT_NEAR(ref::elliptic_k(0.5), gamma_quarter * gamma_quarter / (4.0 * std::sqrt(kPi)),
              1e-14 * 1.8540746773013719);
  // Far from m = 1/2, near the logarithmic singularity and at negative m; 20-digit values from
  // mpmath 1.3 (ellipk, ellipe) evaluated at the binary value of each m.
  struct Row {
    double m, k, e;
  };
  for (const Row& row : {Row{0.9, 2.5780921133481732927, 1.1047747327040733079},
                         Row{0.99, 3.6956373629898742386, 1.0159935450252239477},
                         Row{1.0 - 0x1p-30, 11.783502072029799989, 1.0000000052542901008},
                         Row{-3.0, 1.0782578237498216177, 2.4221120551369190496}}) {
    EXPECT_NEAR(ref::elliptic_k(row.m), row.k, 1e-14 * row.k) << row.m;
    EXPECT_NEAR(ref::elliptic_e(row.m), row.e, 1e-14 * row.e) << row.m;
  }
  // The end point m = 1: K diverges logarithmically, E = 1.
  EXPECT_TRUE(std::isinf(ref::elliptic_k(1.0)));
  EXPECT_DOUBLE_EQ(ref::elliptic_e(1.0), 1.0);
  EXPECT_THROW(ref::elliptic_k(1.5), std::invalid_argument);
  EXPECT_THROW(ref::elliptic_e(std::nan("")), std::invalid_argument);
}

// libstdc++'s std::comp_ellint_1/2 use Carlson's symmetric forms, an algorithm independent of
// the AGM. They take the modulus k; each k below has few enough bits that m = k^2 is exact,
// since rounding m would move K by far more than 1e-14 near m = 1. The tolerances are set by
// libstdc++, whose comp_ellint_2 is off by 3e-14 at m = 0.9 and 1.4e-13 at 1 - m = 3e-8,
// where the AGM agrees with mpmath to 2e-15; KnownValues holds the 1e-14 requirement.
TEST(EllipticIntegrals, AgreeWithCarlsonFormsOfTheStandardLibrary) {
  for (double k : {0x1p-20, 0.125, 0.5, 0.75, 0.9375, 0.99609375, 1.0 - 0x1p-20, 1.0 - 0x1p-26}) {
    const double m = k * k;
    EXPECT_NEAR(ref::elliptic_k(m), std::comp_ellint_1(k), 1e-13 * std::comp_ellint_1(k)) << k;
    EXPECT_NEAR(ref::elliptic_e(m), std::comp_ellint_2(k), 5e-13 * std::comp_ellint_2(k)) << k;
  }
}

// Legendre's relation E K' + E' K - K K' = pi/2 (DLMF 19.7.1), primes meaning parameter 1 - m.
TEST(EllipticIntegrals, LegendreRelation) {
  for (double m : {0.01, 0.2, 0.5, 0.8, 0.97}) {
    const double k = ref::elliptic_k(m);
    const double e = ref::elliptic_e(m);
    const double kc = ref::elliptic_k(1.0 - m);
    const double ec = ref::elliptic_e(1.0 - m);
    EXPECT_NEAR(e * kc + ec * k - k * kc, kPi / 2.0, 1e-14) << m;
  }
}

// Negative parameter through the imaginary-modulus transformation (A&S 17.4.17-18):
// K(-m) = K(m/(1+m)) / sqrt(1+m), E(-m) = sqrt(1+m) E(m/(1+m)).
TEST(EllipticIntegrals, NegativeParameter) {
  for (double m : {0.1, 1.0, 5.0}) {
    const double mu = m / (1.0 + m);
    EXPECT_NEAR(ref::elliptic_k(-m), ref::elliptic_k(mu) / std::sqrt(1.0 + m), 1e-14) << m;
    EXPECT_NEAR(ref::elliptic_e(-m), std::sqrt(1.0 + m) * ref::elliptic_e(mu), 1e-14) << m;
  }
}

// ---------------------------------------------------------------------------------------------
// B1: large-deflection cantilever under a dead transverse tip load
// ---------------------------------------------------------------------------------------------

struct MattiassonRow {
  double lambda;
  double u_over_l;
  double w_over_l;
  double theta;
};

// Published data: Mattiasson, IJNME 17 (1981) 145, as quoted in VALIDATION.md B1, rounded to
// five decimals. This is the one place the table lives; the reference is computed.
constexpr std::array<MattiassonRow, 10> kMattiasson{{
    {1.0, 0.05643, 0.30172, 0.46135},
    {2.0, 0.16064, 0.49346, 0.78175},
    {3.0, 0.25442, 0.60325, 0.98602},
    {4.0, 0.32894, 0.66996, 1.12124},
    {5.0, 0.38763, 0.71379, 1.21537},
    {6.0, 0.43459, 0.74457, 1.28370},
    {7.0, 0.47293, 0.76737, 1.33496},
    {8.0, 0.50483, 0.78498, 1.37443},
    {9.0, 0.53182, 0.79906, 1.40547},
    {10.0, 0.55500, 0.81061, 1.43029},
}};

// Half a unit in the fifth decimal: the computed value must round to the published digits.
// The 1e-12 allows for the binary representation of the decimal table entries.
constexpr double kFifthDecimal = 0.5e-5 + 1e-12;

TEST(ElasticaTipLoad, ReproducesMattiassonTable) {
  for (const MattiassonRow& row : kMattiasson) {
    const ref::CantileverTipLoad tip = ref::elastica_tip_load(row.lambda);
    EXPECT_NEAR(tip.u_over_l, row.u_over_l, kFifthDecimal) << "lambda = " << row.lambda;
    EXPECT_NEAR(tip.w_over_l, row.w_over_l, kFifthDecimal) << "lambda = " << row.lambda;
    EXPECT_NEAR(tip.tip_rotation, row.theta, kFifthDecimal) << "lambda = " << row.lambda;
  }
}

// Bisshopp & Drucker's closed form, evaluated with the standard library's incomplete elliptic
// integrals (modulus argument). Derivation: theta'^2 = 2 lambda (sin theta0 - sin theta); the
// substitution 1 + sin(theta) = 2 q^2 sin^2(phi), q^2 = (1 + sin theta0) / 2, maps the clamp to
// sin(phi0) = 1 / (q sqrt 2) and the tip to phi = pi/2, and gives
//   sqrt(lambda) = K(q) - F(q, phi0),
//   x_tip = 2 q cos(phi0) / sqrt(lambda),
//   w = 1 - 2 (E(q) - E(q, phi0)) / sqrt(lambda).
// This checks the shooting solver's accuracy far below the table's five digits.
ref::CantileverTipLoad bisshopp_drucker(double lambda) {
  const auto phi0 = [](double q) { return std::asin(1.0 / (q * std::sqrt(2.0))); };
  const auto length_minus_one = [&](double q) {
    return (std::comp_ellint_1(q) - std::ellint_1(q, phi0(q))) / std::sqrt(lambda) - 1.0;
  };
  double lo = 1.0 / std::sqrt(2.0); // theta0 = 0: zero length
  double hi = 1.0 - 1e-15;          // theta0 -> pi/2: length -> infinity
  for (int i = 0; i < 200; ++i) {
    const double mid = 0.5 * (lo + hi);
    if (mid <= lo || mid >= hi) break;
    (length_minus_one(mid) < 0.0 ? lo : hi) = mid;
  }
  const double q = 0.5 * (lo + hi);
  const double p0 = phi0(q);
  const double root = std::sqrt(lambda);
  return {1.0 - 2.0 * q * std::cos(p0) / root,
          1.0 - 2.0 * (std::comp_ellint_2(q) - std::ellint_2(q, p0)) / root,
          std::asin(2.0 * q * q - 1.0)};
}

TEST(ElasticaTipLoad, AgreesWithEllipticIntegralSolution) {
  for (double lambda : {0.01, 0.5, 1.0, 3.0, 7.5, 10.0, 20.0, 50.0}) {
    const ref::CantileverTipLoad tip = ref::elastica_tip_load(lambda);
    const ref::CantileverTipLoad exact = bisshopp_drucker(lambda);
    EXPECT_NEAR(tip.u_over_l, exact.u_over_l, 1e-9) << "lambda = " << lambda;
    EXPECT_NEAR(tip.w_over_l, exact.w_over_l, 1e-9) << "lambda = " << lambda;
    EXPECT_NEAR(tip.tip_rotation, exact.tip_rotation, 1e-9) << "lambda = " << lambda;
  }
}

TEST(ElasticaTipLoad, SmallLoadLimitIsLinearBeamTheory) {
  // w = lambda/3, theta = lambda/2 (E I w'' = P (L - x)) with relative corrections O(lambda^2);
  // u = int_0^1 w'^2 / 2 with w' = lambda (s - s^2/2), i.e. lambda^2 / 15, to leading order.
  const double lambda = 1e-4;
  const ref::CantileverTipLoad tip = ref::elastica_tip_load(lambda);
  EXPECT_NEAR(tip.w_over_l, lambda / 3.0, 1e-7 * lambda);
  EXPECT_NEAR(tip.tip_rotation, lambda / 2.0, 1e-7 * lambda);
  EXPECT_NEAR(tip.u_over_l, lambda * lambda / 15.0, 1e-6 * lambda * lambda);
  const ref::CantileverTipLoad zero = ref::elastica_tip_load(0.0);
  EXPECT_EQ(zero.w_over_l, 0.0);
  EXPECT_THROW(ref::elastica_tip_load(-1.0), std::invalid_argument);
}

// ---------------------------------------------------------------------------------------------
// Postbuckled cantilever (elastica under an axial dead load)
// ---------------------------------------------------------------------------------------------

struct ShotTip {
  double rotation;
  double lateral;
  double shortening;
  double curvature_at_clamp;
};

// Direct integration of theta'' = -(P/EI) sin(theta), theta(0) = 0, theta'(L) = 0, with
// L = E I = 1, x' = cos(theta), y' = sin(theta) (clamp at the origin, compressive dead force
// -P e_x at the tip). Written independently of analytic.hpp: shooting on theta'(0) with RK4,
// selecting the first buckled mode (theta' > 0 on [0, L), first turning point at L).
ShotTip shoot_buckled(double load_over_critical) {
  const double k2 = load_over_critical * kPi * kPi / 4.0;
  constexpr int kSteps = 4000;
  constexpr double kH = 1.0 / kSteps;
  struct State {
    double theta, dtheta, shortening, y;
  };
  const auto rhs = [k2](const State& s) {
    const double half = std::sin(0.5 * s.theta);
    return State{s.dtheta, -k2 * std::sin(s.theta), 2.0 * half * half, std::sin(s.theta)};
  };
  const auto axpy = [](const State& s, double a, const State& d) {
    return State{s.theta + a * d.theta, s.dtheta + a * d.dtheta, s.shortening + a * d.shortening,
                 s.y + a * d.y};
  };
  // Returns the tip state, or sets `early` when theta' turned negative before the tip.
  const auto integrate = [&](double a, bool& early) {
    State s{0.0, a, 0.0, 0.0};
    early = false;
    for (int i = 0; i < kSteps; ++i) {
      const State d1 = rhs(s);
      const State d2 = rhs(axpy(s, 0.5 * kH, d1));
      const State d3 = rhs(axpy(s, 0.5 * kH, d2));
      const State d4 = rhs(axpy(s, kH, d3));
      s = axpy(s, kH / 6.0, d1);
      s = axpy(s, kH / 3.0, d2);
      s = axpy(s, kH / 3.0, d3);
      s = axpy(s, kH / 6.0, d4);
      if (s.dtheta < 0.0 && i + 1 < kSteps) {
        early = true;
        return s;
      }
    }
    return s;
  };
  // Small a: the linearized mode turns at pi/(2k) < L (early). a >= 2k is over the separatrix
  // of the pendulum (theta' never vanishes), so theta'(L) > 0 there.
  double lo = 1e-6;
  double hi = 2.02 * std::sqrt(k2);
  for (int i = 0; i < 200; ++i) {
    const double mid = 0.5 * (lo + hi);
    if (mid <= lo || mid >= hi) break;
    bool early = false;
    const State s = integrate(mid, early);
    (early || s.dtheta < 0.0 ? lo : hi) = mid;
  }
  const double a = 0.5 * (lo + hi);
  bool early = false;
  const State tip = integrate(a, early);
  return {tip.theta, tip.y, tip.shortening, a};
}

TEST(BuckledCantilever, AgreesWithDirectIntegrationOfTheElastica) {
  for (double r : {1.1, 1.5, 2.0, 4.0}) {
    const ref::BuckledCantilever exact = ref::buckled_cantilever(r, 1.0);
    const ShotTip shot = shoot_buckled(r);
    EXPECT_NEAR(exact.tip_rotation, shot.rotation, 1e-6) << "P/Pcr = " << r;
    EXPECT_NEAR(exact.modulus_p, std::sin(0.5 * shot.rotation), 1e-6) << "P/Pcr = " << r;
    EXPECT_NEAR(exact.tip_lateral, shot.lateral, 1e-6) << "P/Pcr = " << r;
    EXPECT_NEAR(exact.tip_axial_shortening, shot.shortening, 1e-6) << "P/Pcr = " << r;
    // Moment equilibrium at the clamp: E I theta'(0) = P y(L).
    EXPECT_NEAR(shot.curvature_at_clamp, r * kPi * kPi / 4.0 * shot.lateral, 1e-6);
  }
}

TEST(BuckledCantilever, SatisfiesTheLoadEquationAndScalesWithLength) {
  for (double r : {1.0001, 1.1, 2.0, 9.0, 100.0}) {
    const ref::BuckledCantilever b = ref::buckled_cantilever(r, 1.0);
    EXPECT_LT(b.tip_rotation, kPi);
    if (r < 10.0) {
      const double k = ref::elliptic_k(b.modulus_p * b.modulus_p);
      EXPECT_NEAR(std::pow(2.0 * k / kPi, 2), r, 1e-12 * r) << r;
    } else {
      // p^2 = 1 - 4e-13 here: rounding p^2 would shift K by 1e-4, so check the tip rotation
      // instead, through p' = cos(alpha/2) = sin((pi - alpha)/2) and K = ln(4/p') + O(p'^2 K)
      // (DLMF 19.12.1), to which the returned alpha must be accurate near pi.
      const double pc = std::sin(0.5 * (kPi - b.tip_rotation));
      EXPECT_NEAR(std::pow(2.0 * std::log(4.0 / pc) / kPi, 2), r, 1e-8 * r) << r;
    }
    const ref::BuckledCantilever scaled = ref::buckled_cantilever(r, 2.5);
    EXPECT_DOUBLE_EQ(scaled.tip_rotation, b.tip_rotation);
    EXPECT_NEAR(scaled.tip_lateral, 2.5 * b.tip_lateral, 1e-14);
    EXPECT_NEAR(scaled.tip_axial_shortening, 2.5 * b.tip_axial_shortening, 1e-14);
  }
}

TEST(BuckledCantilever, NearBifurcationFollowsTheAsymptote) {
  // (2K/pi)^2 = 1 + p^2/2 + O(p^4), so alpha = sqrt(8 (P/Pcr - 1)) to leading order, and the
  // deflected shape is the Euler mode y = delta (1 - cos(pi s / 2L)): delta = 2 p L / K -> 4 p/pi.
  const double eps = 1e-8;
  const ref::BuckledCantilever b = ref::buckled_cantilever(1.0 + eps, 1.0);
  EXPECT_NEAR(b.tip_rotation, std::sqrt(8.0 * eps), 1e-6 * std::sqrt(8.0 * eps));
  EXPECT_NEAR(b.tip_lateral, 4.0 * b.modulus_p / kPi, 1e-6 * b.tip_lateral);
  const ref::BuckledCantilever at_critical = ref::buckled_cantilever(1.0, 1.0);
  EXPECT_EQ(at_critical.tip_lateral, 0.0);
  EXPECT_THROW(ref::buckled_cantilever(0.9, 1.0), std::domain_error);
  EXPECT_THROW(ref::buckled_cantilever(2.0, 0.0), std::invalid_argument);
}

// ---------------------------------------------------------------------------------------------
// Beam-column, small-deflection cantilever, shear coefficient
// ---------------------------------------------------------------------------------------------

TEST(BeamColumn, TendsToLinearCantileverAsAxialLoadVanishes) {
  const double ei = 2.0;
  const double length = 3.0;
  const double h = 0.01;
  const double linear = h * length * length * length / (3.0 * ei);
  EXPECT_DOUBLE_EQ(ref::beam_column_cantilever_tip_deflection(0.0, h, ei, length), linear);
  const double p_cr = kPi * kPi * ei / (4.0 * length * length);
  for (double fraction : {1e-12, 1e-8, 1e-4}) {
    const double delta = ref::beam_column_cantilever_tip_deflection(fraction * p_cr, h, ei, length);
    // Amplification 1 + (2/5) u + (17/105) u^2 + O(u^3), u = P L^2 / EI = (pi^2 / 4) P / Pcr.
    const double u = kPi * kPi / 4.0 * fraction;
    EXPECT_NEAR(delta / linear, 1.0 + 0.4 * u + 17.0 / 105.0 * u * u, u * u * u + 1e-15)
        << fraction;
  }
}

TEST(BeamColumn, SeriesAndClosedFormMeetAtTheSwitch) {
  // The series is used for |P L^2 / EI| < 0.01; both sides of the switch agree to round-off of
  // the closed form there (its cancellation in tan(x) - x costs about eps / x^2 = 2e-14).
  for (double u : {-0.01, 0.01}) {
    const double below =
        ref::beam_column_cantilever_tip_deflection(u * (1.0 - 1e-12), 1.0, 1.0, 1.0);
    const double above =
        ref::beam_column_cantilever_tip_deflection(u * (1.0 + 1e-12), 1.0, 1.0, 1.0);
    EXPECT_NEAR(below, above, 1e-13) << u;
  }
}

TEST(BeamColumn, BlowsUpNearTheCriticalLoad) {
  const double ei = 1.0;
  const double length = 1.0;
  const double p_cr = kPi * kPi / 4.0;
  const double linear = 1.0 / 3.0;
  double previous = linear;
  for (double fraction : {0.5, 0.9, 0.99, 0.999, 0.9999}) {
    const double delta =
        ref::beam_column_cantilever_tip_deflection(fraction * p_cr, 1.0, ei, length);
    EXPECT_GT(delta, previous) << fraction;
    previous = delta;
  }
  // A simple pole at Pcr: with r = P/Pcr, pi/2 - kL ~ (pi/4)(1 - r) and tan(kL) ~ 1/(pi/2 - kL),
  // so (1 - r) delta -> 4 H / (pi Pcr k_cr) = 32 H L^3 / (pi^4 EI), with H = 1 here.
  const double fraction = 1.0 - 1e-7;
  const double delta = ref::beam_column_cantilever_tip_deflection(fraction * p_cr, 1.0, ei, length);
  EXPECT_NEAR((1.0 - fraction) * delta, 32.0 / std::pow(kPi, 4), 1e-6);
  EXPECT_THROW(ref::beam_column_cantilever_tip_deflection(p_cr, 1.0, ei, length),
               std::domain_error);
}

TEST(BeamColumn, TensionStiffens) {
  const double linear = 1.0 / 3.0;
  const double delta = ref::beam_column_cantilever_tip_deflection(-4.0, 1.0, 1.0, 1.0);
  // k L = 2: delta = (2 - tanh 2) / (4 * 2).
  EXPECT_NEAR(delta, (2.0 - std::tanh(2.0)) / 8.0, 1e-15);
  EXPECT_LT(delta, linear);
}

TEST(SmallDeflectionCantilever, BendingPlusShear) {
  EXPECT_DOUBLE_EQ(ref::cantilever_small_deflection(2.0, 3.0, 4.0, 5.0),
                   2.0 * 27.0 / 12.0 + 2.0 * 3.0 / 5.0);
  EXPECT_DOUBLE_EQ(ref::cantilever_small_deflection(2.0, 3.0, 4.0, HUGE_VAL), 2.0 * 27.0 / 12.0);
  EXPECT_THROW(ref::cantilever_small_deflection(1.0, 1.0, 0.0, 1.0), std::invalid_argument);
}

TEST(ShearCoefficient, CowperCircle) {
  EXPECT_DOUBLE_EQ(ref::timoshenko_shear_coefficient_circle(0.0), 6.0 / 7.0);
  EXPECT_NEAR(ref::timoshenko_shear_coefficient_circle(0.3), 7.8 / 8.8, 1e-15);
  EXPECT_DOUBLE_EQ(ref::timoshenko_shear_coefficient_circle(0.5), 9.0 / 10.0);
  EXPECT_THROW(ref::timoshenko_shear_coefficient_circle(0.6), std::invalid_argument);
}

} // namespace
