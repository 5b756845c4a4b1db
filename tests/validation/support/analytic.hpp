#pragma once
/// @file
/// Analytic reference solutions for the beam validation tests (VALIDATION.md, B1-B7).
///
/// Everything here is computed from its formula at run time (elliptic integrals by the
/// arithmetic-geometric mean, the large-deflection cantilever by shooting), so a test compares
/// the element against the mathematics rather than against a pasted table; the published tables
/// appear only in test_analytic.cpp, which checks these functions against them.
///
/// Header-only and standard-library-only, so a validation test can include it without linking
/// anything. Invalid arguments throw std::invalid_argument; arguments outside the range where a
/// formula describes an equilibrium throw std::domain_error.

#include <algorithm>
#include <array>
#include <cfloat>
#include <cmath>
#include <cstddef>
#include <numbers>
#include <stdexcept>
#include <string>

namespace entangle::reference {

namespace detail {

/// K(m), E(m) and S = 1 - E(m)/K(m) from one AGM iteration.
struct EllipticKE {
  double k;
  double e;
  double one_minus_e_over_k;
};

/// Complete elliptic integrals from the AGM of (1, sqrt(1 - m)).
///
/// `m` and `m1 = 1 - m` are passed separately so that callers who know the complementary
/// modulus (buckled_cantilever, where m -> 1 for large loads) keep the full relative precision
/// of 1 - m, which rounding m itself would lose.
///
/// K = pi / (2 M(1, b0)); E = K (1 - S) with S = sum_{n>=0} 2^(n-1) c_n^2, c_0^2 = m,
/// c_{n+1} = (a_n - b_n)/2 (Abramowitz & Stegun 17.6.1-17.6.4; DLMF 19.8.1, 19.8.6).
/// S is returned as well because 1 - E/K is exactly S, free of the cancellation that forming
/// 1 - E/K from E and K would suffer for small m.
inline EllipticKE elliptic_ke_agm(double m, double m1) {
  double a = 1.0;
  double b = std::sqrt(m1);
  double sum = 0.5 * m; // n = 0 term: 2^-1 c_0^2
  double weight = 0.5;
  // Convergence is quadratic: c_{n+1} = c_n^2 / (4 a_{n+1}), so a handful of iterations reach
  // round-off for any m < 1; 64 is a guard against a NaN slipping through, never reached.
  for (int n = 0; n < 64; ++n) {
    const double c = 0.5 * (a - b);
    const double a_next = 0.5 * (a + b);
    b = std::sqrt(a * b);
    a = a_next;
    weight *= 2.0;
    sum += weight * c * c;
    if (std::abs(c) <= 0.5 * DBL_EPSILON * a) break;
  }
  const double k = std::numbers::pi / (2.0 * a);
  return {k, k * (1.0 - sum), sum};
}

inline void require(bool condition, const std::string& message) {
  if (!condition) throw std::invalid_argument("entangle::reference: " + message);
}

inline void require_domain(bool condition, const std::string& message) {
  if (!condition) throw std::domain_error("entangle::reference: " + message);
}

} // namespace detail

/// Complete elliptic integral of the first kind, K(m) = int_0^{pi/2} dphi / sqrt(1 - m sin^2 phi),
/// with the *parameter* m = k^2 (not the modulus k; std::comp_ellint_1 takes the modulus).
///
/// Arithmetic-geometric mean, K = pi / (2 AGM(1, sqrt(1 - m))) (A&S 17.6.1; DLMF 19.8.5).
/// Relative accuracy about 4e-16 for m in (-inf, 1) (checked against mpmath, including
/// 1 - m = 1e-15). K(1) = +inf.
/// @throws std::invalid_argument if m > 1 or m is NaN.
inline double elliptic_k(double m) {
  detail::require(m <= 1.0, "elliptic_k: parameter m must be <= 1");
  if (m == 1.0) return HUGE_VAL;
  return detail::elliptic_ke_agm(m, 1.0 - m).k;
}

/// Complete elliptic integral of the second kind, E(m) = int_0^{pi/2} sqrt(1 - m sin^2 phi) dphi,
/// with the parameter m = k^2.
///
/// From the same AGM as K: E = K (1 - sum_{n>=0} 2^(n-1) c_n^2) (A&S 17.6.3-17.6.4;
/// DLMF 19.8.6). Relative accuracy about 4e-16 for m <= 0.999; it degrades like eps K as
/// m -> 1 (K (1 - S) cancels), to 3e-15 at 1 - m = 1e-15. E(1) = 1.
/// @throws std::invalid_argument if m > 1 or m is NaN.
inline double elliptic_e(double m) {
  detail::require(m <= 1.0, "elliptic_e: parameter m must be <= 1");
  if (m == 1.0) return 1.0;
  return detail::elliptic_ke_agm(m, 1.0 - m).e;
}

/// Tip of the exact inextensible elastica of a cantilever under a dead transverse tip force.
struct CantileverTipLoad {
  double u_over_l;     ///< axial shortening of the tip / L (>= 0)
  double w_over_l;     ///< transverse tip deflection / L, in the direction of the force
  double tip_rotation; ///< rotation of the tip tangent, radians, in [0, pi/2)
};

/// Large-deflection cantilever, dead tip load (VALIDATION.md B1; Bisshopp & Drucker, Q. Appl.
/// Math. 3 (1945) 272; tabulated by Mattiasson, IJNME 17 (1981) 145).
///
/// Conventions: clamped at s = 0 with the axis along x; force P along +y at s = L, direction
/// fixed; lambda = P L^2 / (E I). theta(s) is the tangent angle from x. Moment equilibrium of
/// the part beyond s, E I theta' = P (x(L) - x(s)), differentiated: theta'' = -lambda cos(theta)
/// in s/L, with theta(0) = 0 (clamp) and theta'(1) = 0 (free end, no moment).
/// u/L = int_0^1 (1 - cos theta) ds, w/L = int_0^1 sin theta ds.
///
/// Method: shooting on a = theta'(0) with classical RK4 on (theta, theta', u, w). The principal
/// (uninflected) solution has theta' > 0 on [0, 1) and its first turning point theta' = 0 at
/// exactly s = 1. The first integral theta'^2 = a^2 - 2 lambda sin(theta) shows that for
/// a >= sqrt(2 lambda) theta' never vanishes, and that the arc length to the first turning
/// point grows monotonically with a; so the residual "-(1 - s) if theta' turns at s < 1,
/// else theta'(1)" changes sign exactly once on [0, 1.01 sqrt(2 lambda)], and bisection on it
/// finds the principal solution even at loads where inflected solutions (theta' changing sign
/// along the beam) also meet the boundary conditions and a plain root search on theta'(1)
/// could land on one. Step count scales with sqrt(lambda) (the boundary layer at the clamp has
/// width 1/sqrt(lambda)): 2000 steps per unit of sqrt(lambda/10). Against the
/// incomplete-elliptic-integral solution (test_analytic.cpp) the error is below 1e-13 for
/// lambda in [0.01, 50].
/// @throws std::invalid_argument if lambda < 0 or not finite.
inline CantileverTipLoad elastica_tip_load(double lambda) {
  detail::require(std::isfinite(lambda) && lambda >= 0.0,
                  "elastica_tip_load: lambda must be finite and >= 0");
  if (lambda == 0.0) return {0.0, 0.0, 0.0};

  const int steps = 2000 * static_cast<int>(std::ceil(std::sqrt(std::max(lambda, 10.0) / 10.0)));
  const double h = 1.0 / steps;
  using State = std::array<double, 4>; // theta, theta', u, w
  const auto rhs = [lambda](const State& y) -> State {
    const double half_sin = std::sin(0.5 * y[0]);
    // 1 - cos(theta) written as 2 sin^2(theta/2): no cancellation for small rotations.
    return {y[1], -lambda * std::cos(y[0]), 2.0 * half_sin * half_sin, std::sin(y[0])};
  };
  // Integrates from s = 0 with theta'(0) = a. Returns the final state; `turned_at` is the
  // arc length where theta' first became negative, or 1 if it stayed >= 0.
  const auto shoot = [&](double a, double& turned_at) -> State {
    State y{0.0, a, 0.0, 0.0};
    turned_at = 1.0;
    for (int i = 0; i < steps; ++i) {
      const State k1 = rhs(y);
      State t;
      for (std::size_t j = 0; j < 4; ++j) t[j] = y[j] + 0.5 * h * k1[j];
      const State k2 = rhs(t);
      for (std::size_t j = 0; j < 4; ++j) t[j] = y[j] + 0.5 * h * k2[j];
      const State k3 = rhs(t);
      for (std::size_t j = 0; j < 4; ++j) t[j] = y[j] + h * k3[j];
      const State k4 = rhs(t);
      for (std::size_t j = 0; j < 4; ++j)
        y[j] += h / 6.0 * (k1[j] + 2.0 * k2[j] + 2.0 * k3[j] + k4[j]);
      if (y[1] < 0.0 && i + 1 < steps) {
        turned_at = (i + 1) * h;
        return y;
      }
    }
    return y;
  };
  const auto residual = [&](double a) {
    double turned_at = 1.0;
    const State y = shoot(a, turned_at);
    return turned_at < 1.0 ? -(1.0 - turned_at) : y[1];
  };

  double lo = 0.0;                            // residual < 0: theta'(1) = -lambda at a = 0
  double hi = 1.01 * std::sqrt(2.0 * lambda); // above the separatrix: theta' > 0 throughout
  // Bisection to adjacent doubles (about 60 halvings); the residual is cheap enough that
  // robustness beats the speed of a secant method here.
  for (int i = 0; i < 200; ++i) {
    const double mid = 0.5 * (lo + hi);
    if (mid <= lo || mid >= hi) break;
    (residual(mid) < 0.0 ? lo : hi) = mid;
  }
  double turned_at = 1.0;
  const State y = shoot(0.5 * (lo + hi), turned_at);
  return {y[2], y[3], y[0]};
}

/// Linearized (second-order, small lateral deflection) tip deflection of a beam-column
/// cantilever: clamped at x = 0, free end loaded by an axial force P along the axis and a small
/// lateral force H (Timoshenko & Gere, Theory of Elastic Stability, 2nd ed. 1961, chapter 1,
/// beam-columns):
///   delta = H / (P k) (tan(k L) - k L),   k = sqrt(P / (E I)).
///
/// Sign convention: axial_p > 0 is compressive (deflection amplified, blows up as
/// P -> Pcr = pi^2 E I / (4 L^2)); axial_p < 0 is tensile, where the same formula continued to
/// imaginary k reads delta = H / (|P| k) (k L - tanh(k L)). Written as
/// delta = H L^3 / (3 E I) g(P L^2 / (E I)) with g(0) = 1; for |P L^2/EI| < 0.01 g is the
/// Taylor series of 3 (tan x - x) / x^3 in u = x^2 (tan series, A&S 4.3.67), which avoids the
/// cancellation in tan(x) - x and gives the P -> 0 limit H L^3 / (3 E I) exactly.
/// @throws std::invalid_argument if ei <= 0 or length <= 0 or an input is not finite.
/// @throws std::domain_error if axial_p >= Pcr (no bounded linearized equilibrium).
inline double beam_column_cantilever_tip_deflection(double axial_p, double lateral_h, double ei,
                                                    double length) {
  detail::require(std::isfinite(axial_p) && std::isfinite(lateral_h),
                  "beam_column_cantilever_tip_deflection: loads must be finite");
  detail::require(std::isfinite(ei) && ei > 0.0 && std::isfinite(length) && length > 0.0,
                  "beam_column_cantilever_tip_deflection: ei and length must be > 0");
  const double p_cr = std::numbers::pi * std::numbers::pi * ei / (4.0 * length * length);
  detail::require_domain(axial_p < p_cr,
                         "beam_column_cantilever_tip_deflection: axial load must be < Pcr");
  const double linear = lateral_h * length * length * length / (3.0 * ei);
  const double u = axial_p * length * length / ei; // (k L)^2, negative in tension
  double g = 0.0;
  if (std::abs(u) < 0.01) {
    // 3 (tan x - x) / x^3 = 1 + 2/5 u + 17/105 u^2 + 62/945 u^3 + 1382/51975 u^4
    //                     + 21844/2027025 u^5 + ...; the first omitted term is ~4e-15 u^6.
    g = 1.0 + u * (2.0 / 5.0 +
                   u * (17.0 / 105.0 +
                        u * (62.0 / 945.0 + u * (1382.0 / 51975.0 + u * (21844.0 / 2027025.0)))));
  } else if (u > 0.0) {
    const double x = std::sqrt(u);
    g = 3.0 * (std::tan(x) - x) / (x * x * x);
  } else {
    const double x = std::sqrt(-u);
    g = 3.0 * (x - std::tanh(x)) / (x * x * x);
  }
  return linear * g;
}

/// Tip of the postbuckled inextensible elastica of a cantilever under an axial dead load.
struct BuckledCantilever {
  double modulus_p;    ///< p = sin(alpha / 2), the modulus of the elliptic integrals
  double tip_rotation; ///< alpha, rotation of the tip tangent, radians, in [0, pi)
  double tip_lateral;  ///< lateral tip deflection delta = 2 p L / K(p^2), >= 0
  /// L - x_tip = 2 L (1 - E(p^2) / K(p^2)); exceeds L (tip behind the clamp) once 2 E < K,
  /// i.e. alpha > 2.2813 (130.7 deg), P/Pcr > 2.1834.
  double tip_axial_shortening;
};

/// Postbuckled cantilever ("elastica" of Euler's column; Timoshenko & Gere, Theory of Elastic
/// Stability, 2nd ed. 1961, section 2.7).
///
/// Conventions: clamped at s = 0 with the axis along +x; a dead compressive force P = -P e_x
/// at the free end s = L; theta(s) the tangent angle from x; the branch buckled towards +y
/// (the mirror image is equally valid). Moment of the tip force about the section at s:
/// E I theta' = P (y(L) - y(s)), differentiated: theta'' = -k^2 sin(theta), k^2 = P / (E I),
/// theta(0) = 0, theta'(L) = 0. First integral: theta' = 2 k sqrt(p^2 - sin^2(theta/2)) with
/// p = sin(alpha/2), alpha = theta(L). With sin(theta/2) = p sin(phi):
///   k L = K(p^2),  so  P / Pcr = (2 K(p^2) / pi)^2,  Pcr = pi^2 E I / (4 L^2);
///   y(L) = theta'(0) / k^2 = 2 p / k = 2 p L / K;
///   x(L) = int cos(theta) ds = (2 E(p^2) - K(p^2)) / k = L (2 E / K - 1),
///   so the axial shortening of the tip is L - x(L) = 2 L (1 - E / K).
/// All of these depend on P/Pcr and L only (E I drops out). Verified against a direct shooting
/// integration of the ODE in test_analytic.cpp.
///
/// Solved in the complementary modulus p' = cos(alpha/2): K(p^2) = pi / (2 AGM(1, p')), so the
/// load equation is AGM(1, p') = sqrt(Pcr / P), monotone in p'; bisection on log p' keeps full
/// relative precision of p' (and so of pi - alpha) even when P/Pcr is large and p -> 1.
/// P/Pcr = 1 gives the bifurcation point (all zero).
/// @throws std::invalid_argument if length <= 0 or an input is not finite.
/// @throws std::domain_error if load_over_critical < 1 (only the straight equilibrium exists)
///   or so large (> about 2e5) that p' would underflow.
inline BuckledCantilever buckled_cantilever(double load_over_critical, double length) {
  detail::require(std::isfinite(load_over_critical) && std::isfinite(length) && length > 0.0,
                  "buckled_cantilever: inputs must be finite and length > 0");
  detail::require_domain(load_over_critical >= 1.0,
                         "buckled_cantilever: P/Pcr must be >= 1 for a buckled equilibrium");
  if (load_over_critical == 1.0) return {0.0, 0.0, 0.0, 0.0};

  const double target = 1.0 / std::sqrt(load_over_critical); // AGM(1, p') sought
  const auto agm = [](double b) {
    double a = 1.0;
    for (int n = 0; n < 64 && a - b > 0.5 * DBL_EPSILON * a; ++n) {
      const double a_next = 0.5 * (a + b);
      b = std::sqrt(a * b);
      a = a_next;
    }
    return a;
  };
  double lo = std::log(DBL_MIN); // log p'
  double hi = 0.0;               // p' = 1: AGM = 1 > target
  detail::require_domain(agm(DBL_MIN) < target, "buckled_cantilever: P/Pcr too large");
  for (int i = 0; i < 200; ++i) {
    const double mid = 0.5 * (lo + hi);
    if (mid <= lo || mid >= hi) break;
    (agm(std::exp(mid)) < target ? lo : hi) = mid;
  }
  const double pc = std::exp(0.5 * (lo + hi));         // p' = cos(alpha/2)
  const double p = std::sqrt((1.0 - pc) * (1.0 + pc)); // sin(alpha/2), no cancellation in 1-p'^2
  const detail::EllipticKE ke = detail::elliptic_ke_agm(p * p, pc * pc);
  return {p, 2.0 * std::atan2(p, pc), 2.0 * p * length / ke.k,
          2.0 * length * ke.one_minus_e_over_k};
}

/// Small-deflection cantilever tip deflection with shear (VALIDATION.md B7; Timoshenko beam):
/// delta = P L^3 / (3 E I) + P L / (k G A), bending plus shear flexibility of a cantilever with
/// a tip force P (Timoshenko & Gere, Mechanics of Materials; any strength-of-materials text).
/// `kga` is the shear stiffness k G A; pass +inf for an Euler-Bernoulli beam.
/// @throws std::invalid_argument if length, ei or kga is not > 0.
inline double cantilever_small_deflection(double p, double length, double ei, double kga) {
  detail::require(length > 0.0 && ei > 0.0 && kga > 0.0,
                  "cantilever_small_deflection: length, ei and kga must be > 0");
  return p * length * length * length / (3.0 * ei) + p * length / kga;
}

/// Timoshenko shear coefficient of a solid circular section, k = 6 (1 + nu) / (7 + 6 nu)
/// (Cowper, "The shear coefficient in Timoshenko's beam theory", J. Appl. Mech. 33 (1966) 335);
/// 6/7 at nu = 0, 0.886 at nu = 0.3.
/// @throws std::invalid_argument if nu is outside (-1, 0.5].
inline double timoshenko_shear_coefficient_circle(double nu) {
  detail::require(nu > -1.0 && nu <= 0.5,
                  "timoshenko_shear_coefficient_circle: nu must be in (-1, 0.5]");
  return 6.0 * (1.0 + nu) / (7.0 + 6.0 * nu);
}

} // namespace entangle::reference
