#pragma once
/// @file
/// Small Eigen aliases shared by every module.

#include <Eigen/Core>
#include <Eigen/Geometry>

namespace entangle {

using Vec3 = Eigen::Vector3d;
using Mat3 = Eigen::Matrix3d;
using VecX = Eigen::VectorXd;
using MatX = Eigen::MatrixXd;

/// Unknowns per beam node: centroid position (3) and two section directors (3 + 3),
/// seed eq. (2) and (5).
inline constexpr int kDofsPerNode = 9;

} // namespace entangle
