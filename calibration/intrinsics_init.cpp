#include "calibration/intrinsics_init.hpp"

#include <cmath>

#include <Eigen/Dense>

namespace btfkit::calibration {
namespace {

// Pixels -> coordinates of order 1 about the image centre, for a well-conditioned system.
Eigen::Matrix3d normaliser(int width, int height) {
  const double s = 2.0 / std::max(width, height);
  Eigen::Matrix3d n;
  n << s, 0, -s * (width - 1) / 2.0, 0, s, -s * (height - 1) / 2.0, 0, 0, 1;
  return n;
}

// Zhang's row v_ij for B = K^-T K^-1 in the order (B11, B12, B22, B13, B23, B33).
Eigen::Matrix<double, 1, 6> v_row(const Eigen::Matrix3d& H, int i, int j) {
  const Eigen::Vector3d a = H.col(i), b = H.col(j);
  Eigen::Matrix<double, 1, 6> v;
  v << a(0) * b(0), a(0) * b(1) + a(1) * b(0), a(1) * b(1), a(2) * b(0) + a(0) * b(2), a(2) * b(1) + a(1) * b(2),
      a(2) * b(2);
  return v;
}

std::optional<IntrinsicsGuess> zhang(const std::vector<Eigen::Matrix3d>& Hn) {
  if (Hn.size() < 3) return std::nullopt;
  Eigen::MatrixXd V(2 * Hn.size() + 1, 6);
  for (size_t k = 0; k < Hn.size(); ++k) {
    V.row(long(2 * k)) = v_row(Hn[k], 0, 1);
    V.row(long(2 * k + 1)) = v_row(Hn[k], 0, 0) - v_row(Hn[k], 1, 1);
  }
  V.row(V.rows() - 1) << 0, 1, 0, 0, 0, 0;  // zero skew
  V.row(V.rows() - 1) *= V.topRows(V.rows() - 1).norm();
  const Eigen::JacobiSVD<Eigen::MatrixXd> svd(V, Eigen::ComputeFullV);
  const Eigen::VectorXd b = svd.matrixV().col(5);
  const double B11 = b(0), B12 = b(1), B22 = b(2), B13 = b(3), B23 = b(4), B33 = b(5);
  const double d = B11 * B22 - B12 * B12;
  if (!(std::abs(d) > 0) || B11 == 0) return std::nullopt;
  const double v0 = (B12 * B13 - B11 * B23) / d;
  const double lambda = B33 - (B13 * B13 + v0 * (B12 * B13 - B11 * B23)) / B11;
  const double fx2 = lambda / B11, fy2 = lambda * B11 / d;
  if (!(fx2 > 0 && fy2 > 0)) return std::nullopt;
  IntrinsicsGuess g;
  g.fx = std::sqrt(fx2);
  g.fy = std::sqrt(fy2);
  g.cx = -B13 * fx2 / lambda;  // zero skew
  g.cy = v0;
  g.method = "zhang";
  return g;
}

// Principal point at the origin (the image centre): h1' B h2 = 0 and h1' B h1 = h2' B h2 with
// B = diag(1/fx^2, 1/fy^2, 1), linear in (1/fx^2, 1/fy^2).
std::optional<IntrinsicsGuess> centred(const std::vector<Eigen::Matrix3d>& Hn, bool equal_focal) {
  Eigen::MatrixXd A(2 * Hn.size(), 2);
  Eigen::VectorXd y(2 * Hn.size());
  for (size_t k = 0; k < Hn.size(); ++k) {
    const Eigen::Matrix3d& H = Hn[k];
    A.row(long(2 * k)) << H(0, 0) * H(0, 1), H(1, 0) * H(1, 1);
    y(long(2 * k)) = -H(2, 0) * H(2, 1);
    A.row(long(2 * k + 1)) << H(0, 0) * H(0, 0) - H(0, 1) * H(0, 1), H(1, 0) * H(1, 0) - H(1, 1) * H(1, 1);
    y(long(2 * k + 1)) = -(H(2, 0) * H(2, 0) - H(2, 1) * H(2, 1));
  }
  double a, b;
  if (equal_focal) {
    const Eigen::VectorXd s = A.rowwise().sum();
    a = b = s.dot(y) / s.squaredNorm();
  } else {
    const Eigen::Vector2d ab = A.colPivHouseholderQr().solve(y);
    a = ab(0), b = ab(1);
  }
  if (!(a > 0 && b > 0)) return std::nullopt;
  return IntrinsicsGuess{1 / std::sqrt(a), 1 / std::sqrt(b), 0, 0, "centred"};
}

}  // namespace

std::optional<IntrinsicsGuess> guess_intrinsics(const std::vector<Eigen::Matrix3d>& homographies, int width,
                                                int height, bool equal_focal, bool centred_principal_point) {
  const Eigen::Matrix3d N = normaliser(width, height);
  std::vector<Eigen::Matrix3d> Hn;
  for (const auto& H : homographies) {
    Eigen::Matrix3d h = N * H;
    Hn.push_back(h / h.norm());
  }
  std::optional<IntrinsicsGuess> g;
  if (!centred_principal_point) {
    g = zhang(Hn);
    // A principal point outside the central half of the image is Zhang's answer to data that do
    // not constrain it (too few tilts), not a lens.
    if (g && (std::abs(g->cx) > 0.5 || std::abs(g->cy) > 0.5 * height / std::max(width, height))) g.reset();
    if (g && equal_focal) g->fx = g->fy = std::sqrt(g->fx * g->fy);
  }
  if (!g) g = centred(Hn, equal_focal);
  if (!g) return std::nullopt;
  // Back to pixels: the normaliser scales by s and moves the centre to the origin.
  const double s = N(0, 0);
  g->fx /= s;
  g->fy /= s;
  g->cx = g->cx / s + (width - 1) / 2.0;
  g->cy = g->cy / s + (height - 1) / 2.0;
  return g;
}

}  // namespace btfkit::calibration
