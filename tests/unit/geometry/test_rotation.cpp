// Unit tests of rotations and frames.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "entangle/geometry/rotation.hpp"

namespace entangle::geometry {
namespace {

TEST(Rotation, RodriguesIsOrthonormalAndTurnsAboutItsAxis) {
  for (const Vec3& omega : {Vec3(0.3, -1.2, 2.0), Vec3(1e-9, 0, 0), Vec3(0, 0, std::numbers::pi)}) {
    const Mat3 r = rotation_matrix(omega);
    EXPECT_LT((r.transpose() * r - Mat3::Identity()).norm(), 1e-14);
    EXPECT_NEAR(r.determinant(), 1.0, 1e-14);
    EXPECT_LT((r * omega - omega).norm(), 1e-14 * (1 + omega.norm()));
    // The rotation angle is |omega|: trace = 1 + 2 cos(angle).
    EXPECT_NEAR(r.trace(), 1 + 2 * std::cos(omega.norm()), 1e-14);
  }
  EXPECT_LT((rotation_matrix(Vec3(0, 0, 2 * std::numbers::pi)) - Mat3::Identity()).norm(), 1e-14);
  EXPECT_LT(
      (rotation_matrix(Vec3(0, 0, 0.5 * std::numbers::pi)) * Vec3::UnitX() - Vec3::UnitY()).norm(),
      1e-15);
}

TEST(Frames, PerpendicularAndParallelTransport) {
  for (const Vec3& t : {Vec3(1, 0, 0), Vec3(0, 1, 0), Vec3(0, 0, 1), Vec3(1, 1, 1).normalized(),
                        Vec3(-0.2, 0.9, 0.1).normalized()}) {
    const Vec3 p = any_perpendicular(t);
    EXPECT_NEAR(p.norm(), 1.0, 1e-15);
    EXPECT_NEAR(p.dot(t), 0.0, 1e-15);
  }
  EXPECT_LT((any_perpendicular(Vec3::UnitX()) - Vec3::UnitY()).norm(), 1e-15);
  const Vec3 from = Vec3(1, 0.2, 0).normalized();
  const Vec3 to = Vec3(0.1, 1, 0.3).normalized();
  EXPECT_LT((parallel_transport(from, from, to) - to).norm(), 1e-14);
  // A vector perpendicular to both is unchanged; opposite directions are handled.
  const Vec3 normal = from.cross(to).normalized();
  EXPECT_LT((parallel_transport(normal, from, to) - normal).norm(), 1e-14);
  EXPECT_LT((parallel_transport(from, from, -from) + from).norm(), 1e-14);
}

} // namespace
} // namespace entangle::geometry
