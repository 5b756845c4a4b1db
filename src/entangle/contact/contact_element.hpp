#pragma once
/// @file
/// The contact element (seed eq. 10-13): a pair of material particles, one on the border of a
/// section of each of two beam elements, with a contact normal, all frozen for the increment
/// (the seed's linearized contact condition, eq. 11). The normal gap is measured between the
/// points of the section borders farthest along the normal, at the particles' abscissas (a
/// section turning in its plane does not move them); the tangential relative displacement
/// between the frozen material particles. Pure kernel: state in, local residual, tangent and
/// updated friction history out.

#include <Eigen/Core>

#include "entangle/contact/contact_law.hpp"
#include "entangle/core/types.hpp"

namespace entangle::contact {

/// Unknowns of a contact element: the 18 of beam element i (nodes a, b: x0, g1, g2), then the
/// 18 of beam element j.
using ContactVector = Eigen::Matrix<double, 36, 1>;
using ContactMatrix = Eigen::Matrix<double, 36, 36>;

/// A material particle of a beam element: the relative abscissa s in [0, 1] from node a to
/// node b and the section coordinates (xi1, xi2) (lengths) along the directors.
struct Particle {
  double s = 0.0;
  double xi1 = 0.0;
  double xi2 = 0.0;
};

/// The 3 x 18 map from a beam element's unknowns to the particle's placement, seed eq. (2):
/// x = sum over nodes N(s) (x0 + xi1 g1 + xi2 g2).
Eigen::Matrix<double, 3, 18> particle_map(const Particle& particle);

/// Everything a contact element needs.
struct ContactInput {
  ContactVector current; ///< unknowns now
  ContactVector start;   ///< unknowns at the start of the increment
  Particle particle_i;
  Particle particle_j;
  Vec3 normal; ///< unit contact normal N, pointing from j to i (seed 3.4)
  /// The normal is the common perpendicular of the two elements' chords (a crossing's, seed
  /// 3.4) and follows them: N = +-(e_i x e_j) / |e_i x e_j| with e the chords now (x0 of node
  /// b less x0 of node a), on the side of `normal`, which then only orients it and keeps the
  /// plane of the friction (frozen). Where the chords have turned nearly parallel
  /// (|e_i x e_j| < kFollowedSine |e_i| |e_j|) the frozen normal is used.
  bool follow_normal = false;
  Vec3 offset_j = Vec3::Zero();       ///< periodic image of element j now (added to its particle)
  Vec3 offset_j_start = Vec3::Zero(); ///< ... and at the start of the increment
  NormalLaw normal_law;
  double friction = 0.0;         ///< Coulomb coefficient mu >= 0
  double reversible_slip = 1e-3; ///< u_T,rev > 0
  FrictionState history;         ///< at the start of the increment
};

/// Result: gap (seed eq. 11), pressure, tangential force, the residual contribution and its
/// exact derivative (unsymmetric when friction acts: the tangential force depends on the
/// pressure), the updated history and the energy dissipated by slip in this increment.
struct ContactOutput {
  double gap = 0.0;
  double pressure = 0.0;
  Vec3 tangential_force = Vec3::Zero();
  ContactVector force = ContactVector::Zero();
  ContactMatrix stiffness = ContactMatrix::Zero();
  FrictionState history;
  double dissipation = 0.0;
  /// Stored energy: the penalty's (normal_energy) plus the elastic tangential spring's,
  /// (mu p / u_rev) |elastic slip|^2 / 2.
  double energy = 0.0;
  /// x_i - x_j of the frozen material particles (to the image offset): how far they have
  /// moved from each other since detection tells whether the element still describes the
  /// contact (ContactSet::largest_slide).
  Vec3 separation = Vec3::Zero();
  /// The normal the gap was measured along: the input's, or the followed one.
  Vec3 normal = Vec3::UnitZ();
};

/// Below this sine of the chords' angle a followed normal (ContactInput::follow_normal) falls
/// back to the frozen one.
inline constexpr double kFollowedSine = 0.05;

ContactOutput contact_element(const ContactInput& input, bool need_tangent);

/// The same into `out`, for an assembly that keeps one output: every field is written but the
/// stiffness, which is written only where it is computed (`need_tangent` and a pressure) and
/// left as it was otherwise, so that no 36 x 36 matrix is zeroed per element.
void contact_element(const ContactInput& input, bool need_tangent, ContactOutput& out);

} // namespace entangle::contact
