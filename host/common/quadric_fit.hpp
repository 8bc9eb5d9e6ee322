// quadric_fit.hpp: the residual of a quadric height field over a point set's PCA plane.
#pragma once
#include <Eigen/Dense>
#include <cmath>

namespace simfilter {

// The dof-corrected residual (sqrt(sum of squares / (m - 6))) of the least-squares height
// h = a + b u + c v + d u^2 + e u v + f v^2 over the PCA frame of the m >= 7 rows of `d` (offsets
// from any reference point, best of unit scale: the ridge below is absolute). The 6 terms span
// the quadrics under any shift of the frame, so the reference point does not change the fit.
template <class Offsets>
double quadric_residual(const Eigen::MatrixBase<Offsets>& d) {
  constexpr int kRows = Offsets::RowsAtCompileTime;
  const Eigen::Index m = d.rows();
  const Eigen::Matrix<double, kRows, 3> c = d.rowwise() - d.colwise().mean();
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(c.transpose() * c);
  const Eigen::Matrix<double, kRows, 3> uvh = d * eig.eigenvectors();  // n, t2, t1
  Eigen::Matrix<double, kRows, 6> a(m, 6);
  for (Eigen::Index j = 0; j < m; ++j) {
    const double u = uvh(j, 2), v = uvh(j, 1);
    a.row(j) << 1.0, u, v, u * u, u * v, v * v;
  }
  const Eigen::Matrix<double, 6, 6> ata =
      a.transpose() * a + 1e-12 * Eigen::Matrix<double, 6, 6>::Identity();
  const Eigen::Matrix<double, 6, 1> coef = ata.ldlt().solve(a.transpose() * uvh.col(0));
  const double ss = (uvh.col(0) - a * coef).squaredNorm();
  return std::sqrt(ss / static_cast<double>(m - 6));
}

}  // namespace simfilter
