// Validation of the fibre beam against analytic and published values (VALIDATION.md B1-B7).
// Each test states its reference and tolerance next to the case.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "support/analytic.hpp"
#include "support/fibre_run.hpp"

#include "entangle/geometry/rotation.hpp"

namespace entangle::validation {
namespace {

using std::numbers::pi;

// B1: large-deflection cantilever under a dead tip load, every lambda from 1 to 10, against
// the exact inextensible elastica (computed by shooting; reproduces Mattiasson's table).
// L/r = 1000 keeps the finite-section effects O((r kappa)^2) below 1e-4. 80 linear elements:
// the second-order discretization error is then ~3e-4 (40 elements give ~1.1e-3 on u/L at
// lambda = 5, see the mesh-convergence case).
TEST(Elastica, TipLoadAllLambdasWithin1e3) {
  const double length = 1.0, radius = 1e-3, young = 1e4;
  const beam::Material material{young, 0.0};
  const double ei = young * second_moment(radius);
  const model::FibreModel model({straight_fibre(length, radius, 80)}, material);
  const int tip = model.n_nodes() - 1;
  for (int lambda = 1; lambda <= 10; ++lambda) {
    const double force = lambda * ei / (length * length);
    const auto result =
        run_fibres(model, {clamp(0), load(tip, Vec3(0, -force, 0))}, settings_with(4 + 2 * lambda));
    const auto exact = reference::elastica_tip_load(lambda);
    const Vec3 x = node_position(result.state, tip);
    const double u = (length - x.x()) / length;
    const double w = -x.y() / length;
    // Tip rotation: the section normal g1 x g2 against the undeformed axis.
    const Vec3 normal =
        director(result.state, tip, 1).cross(director(result.state, tip, 2)).normalized();
    const double theta = std::atan2(-normal.y(), normal.x());
    EXPECT_NEAR(u / exact.u_over_l, 1.0, 1e-3) << "lambda " << lambda;
    EXPECT_NEAR(w / exact.w_over_l, 1.0, 1e-3) << "lambda " << lambda;
    EXPECT_NEAR(theta / exact.tip_rotation, 1.0, 1e-3) << "lambda " << lambda;
    // The clamp carries the load: reaction force +P in y, moment P * (x_tip) about z.
    EXPECT_NEAR(result.reactions[0][1] / force, 1.0, 1e-9);
    EXPECT_NEAR(result.reactions[0][5] / (force * x.x()), 1.0, 1e-6) << "lambda " << lambda;
  }
}

// B7 with the Poisson trap: small-deflection cantilever, nu = 0 and nu = 0.3, within 1% of
// P L^3 / (3 E I) + P L / (k G A). A naive 3D law would be 26% too stiff at nu = 0.3.
TEST(SmallDeflection, CantileverForPoissonRatios) {
  const double length = 1.0, radius = 0.02, young = 1e4;
  for (double nu : {0.0, 0.3, 0.49}) {
    const beam::Material material{young, nu};
    const double ei = young * second_moment(radius);
    const double kga = reference::timoshenko_shear_coefficient_circle(nu) *
                       material.shear_modulus() * area(radius);
    const model::FibreModel model({straight_fibre(length, radius, 40)}, material);
    const int tip = model.n_nodes() - 1;
    const double force = 1e-4 * ei / (length * length);
    const auto result =
        run_fibres(model, {clamp(0), load(tip, Vec3(0, 0, -force))}, settings_with(1));
    const double expected = reference::cantilever_small_deflection(force, length, ei, kga);
    EXPECT_NEAR(-node_position(result.state, tip).z() / expected, 1.0, 0.01) << "nu " << nu;
  }
}

// Mesh convergence: the small-deflection tip deflection converges at second order (linear
// interpolation, one-point axial integration) to this model's exact Timoshenko value, whose
// shear stiffness is G A (the director kinematics carries a shear strain uniform over the
// section, shear coefficient 1).
TEST(MeshConvergence, SecondOrderTipDeflection) {
  const double length = 1.0, radius = 0.02, young = 1e4, nu = 0.3;
  const beam::Material material{young, nu};
  const double ei = young * second_moment(radius);
  const double force = 1e-5 * ei;
  std::vector<double> deflection;
  for (int n : {4, 8, 16, 32}) {
    const model::FibreModel model({straight_fibre(length, radius, n)}, material);
    const int tip = model.n_nodes() - 1;
    const auto result =
        run_fibres(model, {clamp(0), load(tip, Vec3(0, force, 0))}, settings_with(1));
    deflection.push_back(node_position(result.state, tip).y());
  }
  for (std::size_t k = 0; k + 2 < deflection.size(); ++k) {
    const double order =
        std::log2((deflection[k] - deflection[k + 1]) / (deflection[k + 1] - deflection[k + 2]));
    EXPECT_NEAR(order, 2.0, 0.2) << "meshes " << k;
  }
  const double exact = reference::cantilever_small_deflection(
      force, length, ei, material.shear_modulus() * area(radius));
  EXPECT_NEAR(deflection.back() / exact, 1.0, 1e-3);
}

// B2: roll-up. An end rotation of 2 pi about z bends the fibre into a full circle: the tip
// returns to the clamp, the reaction moment is 2 pi E I / L. L/r = 1000. The moment error of
// the linear element is second order, about 0.13 (2 pi / n)^2 (8.7e-3 at 40 elements,
// 2.1e-3 at 80, 4.8e-4 at 160): checked at 80 and 160 elements.
TEST(RollUp, FullCircleReturnsToTheClamp) {
  const double length = 1.0, radius = 1e-3, young = 1e4;
  const beam::Material material{young, 0.3};
  const double ei = young * second_moment(radius);
  const double moment = 2 * pi * ei / length;
  std::vector<double> moment_error;
  for (int n : {80, 160}) {
    const model::FibreModel model({straight_fibre(length, radius, n)}, material);
    const int tip = model.n_nodes() - 1;
    model::NodeCondition end;
    end.node = tip;
    for (int k = 3; k < 9; ++k) end.prescribed[static_cast<std::size_t>(k)] = true;
    end.rotation = Vec3(0, 0, 2 * pi);
    const auto result = run_fibres(model, {clamp(0), end}, settings_with(40));
    EXPECT_LT(node_position(result.state, tip).norm() / length, 1e-3);
    // Half-way node: the top of the circle, at height 2 R = L / pi.
    const Vec3 mid = node_position(result.state, tip / 2);
    EXPECT_NEAR(mid.y() / (length / pi), 1.0, 1e-3);
    // Both supports carry the same moment, in opposite senses.
    EXPECT_NEAR(result.reactions[1][5] / -result.reactions[0][5], 1.0, 1e-6);
    moment_error.push_back(result.reactions[1][5] / moment - 1.0);
  }
  EXPECT_NEAR(std::log2(moment_error[0] / moment_error[1]), 2.0, 0.2);
  EXPECT_LT(std::abs(moment_error[1]), 1e-3);
}

// B3: pure torsion of a circular section, twist = T L / (G J), J = pi r^4 / 2.
TEST(Torsion, ReactionTorqueIsGJTwistOverL) {
  const double length = 1.0, radius = 0.01, young = 1e4, nu = 0.3;
  const beam::Material material{young, nu};
  const double gj = material.shear_modulus() * pi * std::pow(radius, 4) / 2.0;
  const model::FibreModel model({straight_fibre(length, radius, 20)}, material);
  const int tip = model.n_nodes() - 1;
  const double twist = 0.5; // r * twist / L = 0.005
  model::NodeCondition end;
  end.node = tip;
  for (int k = 3; k < 9; ++k) end.prescribed[static_cast<std::size_t>(k)] = true;
  end.rotation = Vec3(twist, 0, 0);
  const auto result = run_fibres(model, {clamp(0), end}, settings_with(2));
  const double torque = gj * twist / length;
  EXPECT_NEAR(result.reactions[1][3] / torque, 1.0, 1e-3);
  EXPECT_NEAR(-result.reactions[0][3] / torque, 1.0, 1e-3);
  EXPECT_NEAR(result.energy / (0.5 * torque * twist), 1.0, 1e-3);
}

// B4: homogeneous stretch. Nominal force N = E A0 lambda (lambda^2 - 1) / 2 for St
// Venant-Kirchhoff in uniaxial stress, whatever nu; the section stretch is
// sqrt(1 - nu (lambda^2 - 1)).
TEST(Stretch, StVenantKirchhoffForceAndLateralContraction) {
  const double length = 1.0, radius = 0.01, young = 1e4;
  for (double nu : {0.0, 0.3, 0.45}) {
    const beam::Material material{young, nu};
    const model::FibreModel model({straight_fibre(length, radius, 10)}, material);
    const int tip = model.n_nodes() - 1;
    const double stretch = 1.2;
    model::NodeCondition start;
    start.node = 0;
    start.prescribed = {true, true, true, false, false, false, false, false, false};
    // The reference directors of a fibre along x are g1 = y, g2 = z: holding the z component
    // of g1 removes the rigid rotation about the axis without restraining the contraction.
    start.prescribed[5] = true;
    model::NodeCondition end;
    end.node = tip;
    end.prescribed = {true, true, true, false, false, false, false, false, false};
    end.displacement = Vec3((stretch - 1.0) * length, 0, 0);
    const auto result = run_fibres(model, {start, end}, settings_with(4));
    const double force = young * area(radius) * stretch * (stretch * stretch - 1.0) / 2.0;
    EXPECT_NEAR(result.reactions[1][0] / force, 1.0, 1e-8) << "nu " << nu;
    const double section = std::sqrt(1.0 - nu * (stretch * stretch - 1.0));
    for (int node : {0, tip / 2, tip}) {
      EXPECT_NEAR(director(result.state, node, 1).norm(), section, 1e-8) << "nu " << nu;
      EXPECT_NEAR(director(result.state, node, 2).norm(), section, 1e-8) << "nu " << nu;
    }
  }
}

// B6: Euler buckling of a cantilever made slightly imperfect by a small lateral tip force H.
// Below the critical load the tip deflection follows the linearized beam-column formula;
// at 1.5 Pcr the column has buckled onto the postbuckled elastica (Pcr = pi^2 E I / (4 L^2),
// shear correction P_E / (k G A) = 2e-5 here).
TEST(Buckling, ImperfectCantileverBeforeAndAfterPcr) {
  const double length = 1.0, radius = 0.01, young = 1e4;
  const beam::Material material{young, 0.0};
  const double ei = young * second_moment(radius);
  const double p_cr = pi * pi * ei / (4 * length * length);
  const model::FibreModel model({straight_fibre(length, radius, 60)}, material);
  const int tip = model.n_nodes() - 1;
  {
    const double p = 0.5 * p_cr, h = 1e-4 * p;
    const auto result = run_fibres(model, {clamp(0), load(tip, Vec3(-p, h, 0))}, settings_with(2));
    const double expected = reference::beam_column_cantilever_tip_deflection(p, h, ei, length);
    EXPECT_NEAR(node_position(result.state, tip).y() / expected, 1.0, 0.01);
  }
  {
    const double p = 1.5 * p_cr, h = 1e-5 * p;
    const auto result = run_fibres(model, {clamp(0), load(tip, Vec3(-p, h, 0))}, settings_with(60));
    const auto exact = reference::buckled_cantilever(1.5, length);
    const Vec3 x = node_position(result.state, tip);
    EXPECT_NEAR(x.y() / exact.tip_lateral, 1.0, 0.01);
    EXPECT_NEAR((length - x.x()) / exact.tip_axial_shortening, 1.0, 0.01);
  }
}

// B5: objectivity. A curved fibre moved rigidly (rotation of 90 and 180 degrees about skew
// axes, plus a translation) by prescribing both ends: the reactions and the energy vanish to
// round-off at the end, though the path in between strains the fibre.
TEST(Objectivity, RigidMotionLeavesNoReactions) {
  const beam::Material material{1e4, 0.3};
  const double radius = 0.01;
  std::vector<Vec3> arc;
  for (int k = 0; k <= 12; ++k) {
    const double a = 0.5 * pi * k / 12;
    arc.emplace_back(std::sin(a), 1 - std::cos(a), 0.1 * a);
  }
  const model::FibreModel model({{arc, 24, radius}}, material);
  const int tip = model.n_nodes() - 1;
  const VecX& ref = model.reference();
  for (double angle : {0.5 * pi, pi}) {
    const Vec3 omega = angle * Vec3(1, -2, 0.7).normalized();
    const Mat3 rot = geometry::rotation_matrix(omega);
    const Vec3 shift(0.3, -0.2, 0.5);
    std::vector<model::NodeCondition> conditions;
    for (int node : {0, tip}) {
      const Vec3 x = ref.segment<3>(model::dof_index(node, 0));
      conditions.push_back(clamp(node, rot * x + shift - x, omega));
    }
    const auto result = run_fibres(model, conditions, settings_with(16));
    const double force_unit = material.young_modulus * radius * radius;
    for (const auto& r : result.reactions)
      for (double v : r) EXPECT_LT(std::abs(v), 1e-10 * force_unit);
    EXPECT_LT(result.energy, 1e-16 * force_unit);
    for (int node = 0; node <= tip; ++node) {
      const Vec3 expected = rot * ref.segment<3>(model::dof_index(node, 0)) + shift;
      EXPECT_LT((node_position(result.state, node) - expected).norm(), 1e-9);
    }
  }
}

} // namespace
} // namespace entangle::validation
