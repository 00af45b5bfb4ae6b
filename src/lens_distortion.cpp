#include "synthreg/lens_distortion.hpp"

#include <Eigen/Eigenvalues>
#include <cmath>
#include <numbers>
#include <vector>

#include "synthreg/error.hpp"

namespace synthreg {

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
const Vec2d kNoPoint(kNaN, kNaN);

double polynomial(const std::vector<double>& a, double s) {
  double value = 0.0;
  for (auto it = a.rbegin(); it != a.rend(); ++it) value = value * s + *it;
  return value;
}

/// The smallest positive s where a0 + a1 s + … + an sⁿ (a0 = 1 > 0 here) first reaches 0,
/// infinity if it never does: the eigenvalues of the companion matrix and, for a badly scaled
/// polynomial whose small root they lose, a scan of a geometric grid up to s = 1e6 refined by
/// bisection; the smaller of the two.
double smallest_positive_root(std::vector<double> a) {
  while (!a.empty() && a.back() == 0.0) a.pop_back();
  const auto n = static_cast<Eigen::Index>(a.size()) - 1;
  double best = std::numeric_limits<double>::infinity();
  if (n < 1) return best;
  Eigen::MatrixXd companion = Eigen::MatrixXd::Zero(n, n);
  for (Eigen::Index i = 1; i < n; ++i) companion(i, i - 1) = 1.0;
  for (Eigen::Index i = 0; i < n; ++i) companion(i, n - 1) = -a[static_cast<std::size_t>(i)] / a[static_cast<std::size_t>(n)];
  const Eigen::VectorXcd roots = Eigen::EigenSolver<Eigen::MatrixXd>(companion, false).eigenvalues();
  for (const std::complex<double>& z : roots)
    if (z.real() > 0.0 && std::abs(z.imag()) <= 1e-9 * (1.0 + std::abs(z.real()))) best = std::min(best, z.real());
  double lo = 0.0;
  for (int i = 0; i <= 4000; ++i) {
    const double s = 1e-8 * std::pow(10.0, 14.0 * i / 4000.0);
    if (s >= best) break;
    if (polynomial(a, s) <= 0.0) {
      double hi = s;
      for (int halving = 0; halving < 200; ++halving) {
        const double mid = 0.5 * (lo + hi);
        (polynomial(a, mid) <= 0.0 ? hi : lo) = mid;
      }
      best = hi;
      break;
    }
    lo = s;
  }
  return best;
}

void check_finite(std::span<const double> c, const std::string& where) {
  for (std::size_t i = 0; i < c.size(); ++i)
    if (!std::isfinite(c[i])) throw Error(where + ": distortion coefficient " + std::to_string(i + 1) + " is not finite");
}

// Kannala–Brandt's θ_d(θ) and its derivative.
double theta_d(const std::array<double, 5>& c, double t) {
  const double t2 = t * t;
  return t * (1.0 + t2 * (c[0] + t2 * (c[1] + t2 * (c[2] + t2 * c[3]))));
}
double theta_d_slope(const std::array<double, 5>& c, double t) {
  const double t2 = t * t;
  return 1.0 + t2 * (3.0 * c[0] + t2 * (5.0 * c[1] + t2 * (7.0 * c[2] + t2 * 9.0 * c[3])));
}

}  // namespace

LensDistortion LensDistortion::brown_conrady(const std::array<double, 5>& k, const std::string& where) {
  check_finite(k, where);
  LensDistortion d;
  d.model_ = Model::brown_conrady;
  d.c_ = k;
  // d(r R(r))/dr = 1 + 3 k1 r² + 5 k2 r⁴ + 7 k3 r⁶, a cubic in s = r².
  d.max_radius_ = std::sqrt(smallest_positive_root({1.0, 3.0 * k[0], 5.0 * k[1], 7.0 * k[4]}));
  return d;
}

LensDistortion LensDistortion::kannala_brandt(const std::array<double, 4>& k, const std::string& where) {
  check_finite(k, where);
  LensDistortion d;
  d.model_ = Model::kannala_brandt;
  d.c_ = {k[0], k[1], k[2], k[3], 0.0};
  // dθ_d/dθ = 1 + 3 k1 θ² + 5 k2 θ⁴ + 7 k3 θ⁶ + 9 k4 θ⁸, a quartic in s = θ²; z > 0 needs θ < 90°.
  const double theta_fold = std::sqrt(smallest_positive_root({1.0, 3.0 * k[0], 5.0 * k[1], 7.0 * k[2], 9.0 * k[3]}));
  d.max_radius_ = theta_fold < std::numbers::pi / 2 ? std::tan(theta_fold) : std::numeric_limits<double>::infinity();
  return d;
}

LensDistortion LensDistortion::from_name(const std::string& model, std::span<const double> c, const std::string& where) {
  if (model == "none" && c.empty()) return {};
  if (model == "brown_conrady" && c.size() == 5) return brown_conrady({c[0], c[1], c[2], c[3], c[4]}, where);
  if (model == "kannala_brandt" && c.size() == 4) return kannala_brandt({c[0], c[1], c[2], c[3]}, where);
  throw Error(where + ": distortion model '" + model + "' with " + std::to_string(c.size()) +
              " coefficients is not known (brown_conrady takes k1,k2,p1,p2,k3; kannala_brandt k1,k2,k3,k4; none none)");
}

std::string LensDistortion::name() const {
  switch (model_) {
    case Model::brown_conrady: return "brown_conrady";
    case Model::kannala_brandt: return "kannala_brandt";
    case Model::none: break;
  }
  return "none";
}

std::span<const double> LensDistortion::coefficients() const {
  switch (model_) {
    case Model::brown_conrady: return {c_.data(), 5};
    case Model::kannala_brandt: return {c_.data(), 4};
    case Model::none: break;
  }
  return {};
}

Vec2d LensDistortion::distort_unchecked(const Vec2d& xy) const {
  const double x = xy.x(), y = xy.y(), r2 = x * x + y * y;
  if (model_ == Model::brown_conrady) {
    const double k1 = c_[0], k2 = c_[1], p1 = c_[2], p2 = c_[3], k3 = c_[4];
    const double radial = 1.0 + r2 * (k1 + r2 * (k2 + r2 * k3));
    return {x * radial + 2.0 * p1 * x * y + p2 * (r2 + 2.0 * x * x), y * radial + p1 * (r2 + 2.0 * y * y) + 2.0 * p2 * x * y};
  }
  if (model_ == Model::kannala_brandt) {
    const double r = std::sqrt(r2);
    if (r == 0.0) return xy;
    return xy * (theta_d(c_, std::atan(r)) / r);
  }
  return xy;
}

Vec2d LensDistortion::distort(const Vec2d& xy) const {
  if (is_none()) return xy;
  if (!(xy.squaredNorm() < max_radius_ * max_radius_)) return kNoPoint;
  return distort_unchecked(xy);
}

double LensDistortion::jacobian_determinant(const Vec2d& xy) const {
  const double x = xy.x(), y = xy.y(), r2 = x * x + y * y;
  if (model_ == Model::brown_conrady) {
    const double k1 = c_[0], k2 = c_[1], p1 = c_[2], p2 = c_[3], k3 = c_[4];
    const double radial = 1.0 + r2 * (k1 + r2 * (k2 + r2 * k3));
    const double slope = 2.0 * k1 + r2 * (4.0 * k2 + r2 * 6.0 * k3);  // ∂R/∂x = x · slope
    const double j11 = radial + x * x * slope + 2.0 * p1 * y + 6.0 * p2 * x;
    const double j12 = x * y * slope + 2.0 * p1 * x + 2.0 * p2 * y;  // = j21
    const double j22 = radial + y * y * slope + 6.0 * p1 * y + 2.0 * p2 * x;
    return j11 * j22 - j12 * j12;
  }
  if (model_ == Model::kannala_brandt) {
    // A radial map ρ(r) = θ_d(atan r): det = (ρ / r) ρ'(r), ρ'(r) = θ_d'(θ) / (1 + r²).
    const double r = std::sqrt(r2);
    if (r == 0.0) return 1.0;
    const double theta = std::atan(r);
    return theta_d(c_, theta) / r * theta_d_slope(c_, theta) / (1.0 + r2);
  }
  return 1.0;
}

Vec2d LensDistortion::undistort(const Vec2d& xy_d) const {
  if (is_none()) return xy_d;
  if (!xy_d.allFinite()) return kNoPoint;
  return model_ == Model::brown_conrady ? undistort_brown_conrady(xy_d) : undistort_kannala_brandt(xy_d);
}

Vec2d LensDistortion::undistort_brown_conrady(const Vec2d& xy_d) const {
  // Newton's method on distort(x) = xy_d from x = xy_d, each step halved until the residual
  // shrinks (so a strong distortion cannot throw it past the fold). A fixed rule: the answer
  // is a pure function of xy_d.
  const double k1 = c_[0], k2 = c_[1], p1 = c_[2], p2 = c_[3], k3 = c_[4];
  Vec2d x = xy_d;
  Vec2d f = distort_unchecked(x) - xy_d;
  for (int iteration = 0; iteration < 100 && f.squaredNorm() > 0.0; ++iteration) {
    const double r2 = x.squaredNorm();
    const double radial = 1.0 + r2 * (k1 + r2 * (k2 + r2 * k3));
    const double slope = 2.0 * k1 + r2 * (4.0 * k2 + r2 * 6.0 * k3);
    const double j11 = radial + x.x() * x.x() * slope + 2.0 * p1 * x.y() + 6.0 * p2 * x.x();
    const double j12 = x.x() * x.y() * slope + 2.0 * p1 * x.x() + 2.0 * p2 * x.y();
    const double j22 = radial + x.y() * x.y() * slope + 6.0 * p1 * x.y() + 2.0 * p2 * x.x();
    const double det = j11 * j22 - j12 * j12;
    if (!(std::abs(det) > 0.0)) break;
    Vec2d step((j22 * f.x() - j12 * f.y()) / det, (j11 * f.y() - j12 * f.x()) / det);
    Vec2d next = x - step, f_next = distort_unchecked(next) - xy_d;
    for (int halving = 0; halving < 30 && !(f_next.squaredNorm() < f.squaredNorm()); ++halving) {
      step *= 0.5;
      next = x - step;
      f_next = distort_unchecked(next) - xy_d;
    }
    if (!(f_next.squaredNorm() < f.squaredNorm())) break;  // no smaller residual in reach: converged
    x = next;
    f = f_next;
  }
  const bool inverse = f.norm() <= 1e-12 * (1.0 + xy_d.norm()) && x.squaredNorm() < max_radius_ * max_radius_;
  return inverse ? x : kNoPoint;
}

Vec2d LensDistortion::undistort_kannala_brandt(const Vec2d& xy_d) const {
  // θ_d = |xy_d| = θ_d(θ), increasing on [0, θ_max]: Newton's method safeguarded by bisection.
  const double target = xy_d.norm();
  if (target == 0.0) return xy_d;
  const double theta_max = std::isinf(max_radius_) ? std::numbers::pi / 2 : std::atan(max_radius_);
  if (!(target < theta_d(c_, theta_max))) return kNoPoint;
  double lo = 0.0, hi = theta_max, theta = std::min(target, 0.5 * (lo + hi));
  for (int iteration = 0; iteration < 200; ++iteration) {
    const double f = theta_d(c_, theta) - target;
    if (f == 0.0) break;
    (f > 0.0 ? hi : lo) = theta;
    double next = theta - f / theta_d_slope(c_, theta);
    if (!(next > lo && next < hi)) next = 0.5 * (lo + hi);
    if (next == theta) break;
    theta = next;
  }
  if (!(theta < std::numbers::pi / 2) || !(std::abs(theta_d(c_, theta) - target) <= 1e-12 * (1.0 + target))) return kNoPoint;
  return xy_d * (std::tan(theta) / target);
}

}  // namespace synthreg
