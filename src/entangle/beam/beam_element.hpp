#pragma once
/// @file
/// The two-node fibre beam element with enriched section kinematics (seed section 2.1).
///
/// Each node carries 9 unknowns: the centroid position x0 and the two section directors g1,
/// g2 (seed eq. (2), (5)), all interpolated linearly along the element. The placement of a
/// particle is x = x0(s) + xi1 g1(s) + xi2 g2(s), so the 3D body has the convected base
/// g_1 = g1, g_2 = g2, g_3 = x0' + xi1 g1' + xi2 g2'. The Green-Lagrange strain in convected
/// components is E_ij = (g_i . g_j - G_ij) / 2 against the same construction on the reference
/// (stress-free) configuration, which may be curved: a fibre at rest has E = 0 exactly.
///
/// Integration: one Gauss point along the axis (reduced integration: no shear or membrane
/// locking, no zero-energy mode for this kinematics, second-order convergence) and the
/// default seven-point disk rule over the section (exact to degree 5).
///
/// Material: St Venant-Kirchhoff with the *section-mean axial split* (docs/theory.md): the 3D
/// law acts on the strain whose axial component is replaced by its mean over the section,
/// and the fluctuation of the axial strain about that mean (bending) is carried by the
/// uniaxial modulus E. The linear director field cannot represent the lateral strain that
/// varies across the section in bending; evaluated naively the 3D law would stiffen bending
/// by (1 - nu) / ((1 + nu)(1 - 2 nu)) (1.35 at nu = 0.3). With the split, E I, E A, G J and
/// the homogeneous stretch with lateral contraction are all those of St Venant-Kirchhoff.
/// The element energy is a smooth function of the nodal unknowns; force and tangent are its
/// exact first and second derivatives (the tangent is symmetric).

#include <Eigen/Core>

#include <array>
#include <optional>
#include <vector>

#include "entangle/beam/material.hpp"
#include "entangle/beam/section_quadrature.hpp"

namespace entangle::beam {

/// Element unknowns: node a (x0, g1, g2), node b (x0, g1, g2).
using ElementVector = Eigen::Matrix<double, 18, 1>;
using ElementMatrix = Eigen::Matrix<double, 18, 18>;

/// What the caller needs; cheaper levels skip work.
enum class Need { energy, force, tangent };

/// Energy, internal force (dW/dq) and tangent (d2W/dq2) of one element.
struct ElementOutput {
  double energy = 0.0;
  ElementVector force = ElementVector::Zero();
  ElementMatrix stiffness = ElementMatrix::Zero();
};

/// What an element's evaluation takes from its stress-free state, per section point: the
/// reference metric G_ij, its inverse G^ij, the integration weight (length, section rule and
/// sqrt(det G)) and the point's section coordinates (lengths). Computed once per element: the
/// reference does not change along a run.
struct SectionPointReference {
  Eigen::Matrix3d metric;
  Eigen::Matrix3d inverse_metric;
  double weight = 0.0;
  double xi1 = 0.0;
  double xi2 = 0.0;
  /// The elasticity in convected components (6 x 6, Voigt) of ElementReference::material,
  /// where it has one.
  Eigen::Matrix<double, 6, 6> elasticity;
};
struct ElementReference {
  double length = 0.0; ///< the centroid chord of the reference state
  std::vector<SectionPointReference> points;
  /// The Lame constants (lambda, mu) the points' elasticity was computed for (none: not
  /// computed). beam_element takes it for a material of these constants, computes it otherwise.
  std::optional<std::array<double, 2>> lame;
};

/// The reference part of an element: `reference` is the stress-free state (its centroid chord
/// gives the element length), `radius` the section radius. Pure function.
ElementReference element_reference(const ElementVector& reference, double radius,
                                   const std::vector<SectionPoint>& rule = default_section_rule());

/// The same with each point's elasticity for `material` (the same numbers beam_element would
/// compute at every evaluation: its results do not change, bit for bit).
ElementReference element_reference(const ElementVector& reference, double radius,
                                   const Material& material,
                                   const std::vector<SectionPoint>& rule = default_section_rule());

/// Evaluates the element in the state `current` from its reference part. Pure function.
ElementOutput beam_element(const ElementReference& reference, const ElementVector& current,
                           const Material& material, Need need);

/// The same into `out`, for an assembly that keeps its outputs: energy and force are written,
/// the stiffness only where `need` is Need::tangent (left as it was otherwise), so that no
/// 18 x 18 matrix is zeroed or copied per element.
void beam_element(const ElementReference& reference, const ElementVector& current,
                  const Material& material, Need need, ElementOutput& out);

/// The same from the stress-free state itself (element_reference, then beam_element).
ElementOutput beam_element(const ElementVector& reference, const ElementVector& current,
                           double radius, const Material& material, Need need,
                           const std::vector<SectionPoint>& rule = default_section_rule());

} // namespace entangle::beam
