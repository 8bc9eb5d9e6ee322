// plane_fit.hpp: the least-squares plane (PCA) of a set of points, in double, on the host.
#pragma once
#include <Eigen/Dense>
#include <cstddef>

namespace simfilter {

// The centroid and the unit normal (smallest-eigenvalue eigenvector of the covariance) of the m
// points X[at(j)], Y[at(j)], Z[at(j)], j < m, taken relative to `origin` (the centroid is
// relative to it too): relative coordinates keep the offsets exact when they are small against
// the coordinates.
struct PlaneFit {
  Eigen::Vector3d centroid;
  Eigen::Vector3d normal;
};

template <class Coords, class At>
PlaneFit fit_plane(const Coords& X, const Coords& Y, const Coords& Z, std::size_t m, At at,
                   const Eigen::Vector3d& origin = Eigen::Vector3d::Zero()) {
  auto point = [&](std::size_t j) {
    const auto q = at(j);
    return Eigen::Vector3d(double(X[q]) - origin.x(), double(Y[q]) - origin.y(),
                           double(Z[q]) - origin.z());
  };
  PlaneFit f;
  f.centroid.setZero();
  for (std::size_t j = 0; j < m; ++j) f.centroid += point(j);
  f.centroid /= static_cast<double>(m);
  Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
  for (std::size_t j = 0; j < m; ++j) {
    const Eigen::Vector3d d = point(j) - f.centroid;
    cov += d * d.transpose();
  }
  f.normal = Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(cov).eigenvectors().col(0);
  return f;
}

}  // namespace simfilter
