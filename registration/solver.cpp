// The shared Gauss–Newton / Levenberg–Marquardt loop and its deterministic chunked reduction.
#include "synthreg/registration/solver.hpp"

#include <cmath>
#include <exception>
#include <limits>

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>
#include <Eigen/SVD>
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <tbb/partitioner.h>
#include <tbb/task_arena.h>

#include "synthreg/error.hpp"

namespace synthreg::reg {

void for_each_chunk(std::size_t n, int threads, const std::function<void(std::size_t, std::size_t, std::size_t)>& body) {
  const std::size_t chunks = (n + kChunkSize - 1) / kChunkSize;
  auto run = [&](std::size_t chunk) { body(chunk, chunk * kChunkSize, std::min(n, (chunk + 1) * kChunkSize)); };
  if (threads == 1 || chunks <= 1) {
    for (std::size_t c = 0; c < chunks; ++c) run(c);
    return;
  }
  auto parallel = [&] {
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, chunks, 1), [&](const tbb::blocked_range<std::size_t>& r) {
      for (std::size_t c = r.begin(); c != r.end(); ++c) run(c);
    });
  };
  if (threads <= 0) {
    parallel();
  } else {
    tbb::task_arena arena(threads);
    arena.execute(parallel);
  }
}

double robust_weight(RobustKernel kernel, double scale, double r) {
  const double a = std::abs(r);
  switch (kernel) {
    case RobustKernel::none:
      return 1.0;
    case RobustKernel::huber:
      return a <= scale ? 1.0 : scale / a;
    case RobustKernel::tukey: {
      if (a >= scale) return 0.0;
      const double u = 1.0 - (a / scale) * (a / scale);
      return u * u;
    }
  }
  return 1.0;
}

std::string kernel_name(RobustKernel kernel) {
  switch (kernel) {
    case RobustKernel::none:
      return "none";
    case RobustKernel::huber:
      return "huber";
    case RobustKernel::tukey:
      return "tukey";
  }
  return "none";
}

RobustKernel parse_kernel(const std::string& name) {
  if (name == "none" || name == "l2") return RobustKernel::none;
  if (name == "huber") return RobustKernel::huber;
  if (name == "tukey") return RobustKernel::tukey;
  throw Error("robust kernel '" + name + "' is not one of none, huber, tukey");
}

Mat3d skew(const Vec3d& v) {
  Mat3d m;
  m << 0.0, -v.z(), v.y(), v.z(), 0.0, -v.x(), -v.y(), v.x(), 0.0;
  return m;
}

Mat4d se3_exp(const Vec6d& delta) {
  const Vec3d omega = delta.head<3>();
  const Vec3d v = delta.tail<3>();
  const double theta = omega.norm();
  const Mat3d W = skew(omega);
  Mat3d R, V;
  if (theta < 1e-10) {
    R = Mat3d::Identity() + W;
    V = Mat3d::Identity() + 0.5 * W;
  } else {
    R = Eigen::AngleAxisd(theta, omega / theta).toRotationMatrix();
    const double t2 = theta * theta;
    V = Mat3d::Identity() + (1.0 - std::cos(theta)) / t2 * W + (theta - std::sin(theta)) / (t2 * theta) * W * W;
  }
  Mat4d T = Mat4d::Identity();
  T.topLeftCorner<3, 3>() = R;
  T.topRightCorner<3, 1>() = V * v;
  return T;
}

Mat4d anchored_exp(const Vec6d& delta, const Vec3d& anchor) {
  Mat4d T = se3_exp(delta);
  // A·E·A⁻¹ = [R, R·(−c) + t + c].
  T.topRightCorner<3, 1>() += anchor - T.topLeftCorner<3, 3>() * anchor;
  return T;
}

Vec3d centroid(const std::vector<Vec3d>& points) {
  Vec3d sum = Vec3d::Zero();
  for (const Vec3d& p : points) sum += p;
  return points.empty() ? sum : Vec3d(sum / static_cast<double>(points.size()));
}

std::string check_cloud(const Cloud& cloud, const char* which, std::size_t min_points) {
  const std::string w(which);
  if (cloud.size() < min_points)
    return w + " cloud has " + std::to_string(cloud.size()) + " points, at least " + std::to_string(min_points) +
           " are needed";
  try {
    cloud.validate(which);
  } catch (const std::exception& e) {
    return e.what();
  }
  // Collinear (or coincident) points leave rotation about their line unobservable.
  Vec3d mean = Vec3d::Zero();
  for (const Vec3d& p : cloud.points) mean += p;
  mean /= static_cast<double>(cloud.size());
  Mat3d cov = Mat3d::Zero();
  for (const Vec3d& p : cloud.points) cov.noalias() += (p - mean) * (p - mean).transpose();
  const Vec3d ev = Eigen::SelfAdjointEigenSolver<Mat3d>(cov, Eigen::EigenvaluesOnly).eigenvalues();
  if (!(ev(2) > 0.0)) return w + " cloud: all points coincide";
  if (ev(1) <= 1e-12 * ev(2)) return w + " cloud: all points are collinear";
  return "";
}

namespace {

RegistrationResult failed(RegistrationResult result, std::string reason) {
  result.status = Status::failed;
  result.converged = false;
  result.reason = std::move(reason);
  return result;
}

}  // namespace

RegistrationResult optimize(std::size_t source_size, const Mat4d& T_guess, const SolverSettings& settings,
                            const std::function<LinearSystem(const Mat4d&)>& linearize_all) {
  RegistrationResult result;
  result.T_target_source = T_guess;
  try {
    if (!T_guess.allFinite()) return failed(result, "the initial guess is not finite");
    const RegistrationOptions& o = settings.options;
    const double n = static_cast<double>(source_size);
    Mat4d T = T_guess;
    double lambda = -1.0;  // LM damping; < 0 until the first system is seen
    Vec6d previous_delta = Vec6d::Zero();  // over-relaxation (settings.overrelax_max)
    bool previous_extrapolated = false;
    LinearSystem sys = linearize_all(T);
    for (int it = 0; it < o.max_iterations; ++it) {
      if (sys.inliers == 0) return failed(result, "no correspondences within max_correspondence_distance");
      result.log.push_back({it, std::sqrt(sys.squared_error / static_cast<double>(sys.inliers)),
                            static_cast<double>(sys.inliers) / n});
      if (!sys.H.allFinite() || !sys.b.allFinite()) return failed(result, "non-finite linear system");
      const Eigen::SelfAdjointEigenSolver<Mat6d> eig(sys.H, Eigen::EigenvaluesOnly);
      if (!(eig.eigenvalues()(0) > 1e-12 * eig.eigenvalues()(5)))
        return failed(result, "degenerate problem: the linear system is singular (an unconstrained direction)");

      Vec6d delta;
      LinearSystem next;
      if (!settings.levenberg_marquardt) {
        delta = sys.H.ldlt().solve(-sys.b);
        Vec6d step = delta;
        if (settings.overrelax_max > 0.0) {
          const auto metric = [&](const Vec6d& d) {
            Vec6d m = d;
            m.head<3>() *= settings.rotation_scale;
            return m;
          };
          const Vec6d now = metric(delta);
          const double before = previous_delta.norm(), norm_now = now.norm();
          bool extrapolated = false;
          if (!previous_extrapolated && before > 0.0 && norm_now > 0.0) {
            const double cosine = now.dot(previous_delta) / (norm_now * before);
            const double rho = norm_now / before;
            if (cosine > 0.95 && rho < 1.0) {
              step *= 1.0 + std::min(settings.overrelax_max, rho / (1.0 - rho));
              extrapolated = true;
            }
          }
          previous_delta = now;
          previous_extrapolated = extrapolated;
        }
        T = anchored_exp(step, settings.anchor) * T;
        next = linearize_all(T);
      } else {
        if (lambda < 0.0) lambda = settings.lm_initial_lambda * sys.H.diagonal().maxCoeff();
        bool accepted = false;
        for (int trial = 0; trial < 10 && !accepted; ++trial) {
          Mat6d damped = sys.H;
          damped.diagonal().array() += lambda;
          delta = damped.ldlt().solve(-sys.b);
          const Mat4d candidate = anchored_exp(delta, settings.anchor) * T;
          next = linearize_all(candidate);
          if (next.inliers > 0 && next.cost <= sys.cost) {
            T = candidate;
            lambda *= 0.1;
            accepted = true;
          } else {
            lambda *= 10.0;
          }
        }
        if (!accepted) {  // no descent left: we are at the minimum the damping can reach
          result.converged = true;
          result.iterations = it + 1;
          next = sys;
          sys = next;
          break;
        }
      }
      if (!delta.allFinite() || !T.allFinite()) return failed(result, "the solver diverged (non-finite pose)");
      result.T_target_source = T;
      result.iterations = it + 1;
      sys = next;
      if (delta.tail<3>().norm() < o.translation_tolerance && delta.head<3>().norm() < o.rotation_tolerance) {
        result.converged = true;
        break;
      }
    }
    result.T_target_source = T;
    if (sys.inliers == 0) return failed(result, "no correspondences within max_correspondence_distance at the end");
    result.rmse = std::sqrt(sys.squared_error / static_cast<double>(sys.inliers));
    result.fitness = static_cast<double>(sys.inliers) / n;
    return result;
  } catch (const std::exception& e) {
    return failed(result, std::string("exception: ") + e.what());
  } catch (...) {
    return failed(result, "unknown exception");
  }
}

RegistrationResult optimize_closed_form(std::size_t source_size, const Mat4d& T_guess, const SolverSettings& settings,
                                        const Vec3d& anchor,
                                        const std::function<PointPairSums(const Mat4d&)>& sum_pairs) {
  RegistrationResult result;
  result.T_target_source = T_guess;
  try {
    if (!T_guess.allFinite()) return failed(result, "the initial guess is not finite");
    const RegistrationOptions& o = settings.options;
    const double n = static_cast<double>(source_size);
    Mat4d T = T_guess;
    PointPairSums sums = sum_pairs(T);
    for (int it = 0; it < o.max_iterations; ++it) {
      if (sums.inliers == 0) return failed(result, "no correspondences within max_correspondence_distance");
      result.log.push_back({it, std::sqrt(sums.squared_error / static_cast<double>(sums.inliers)),
                            static_cast<double>(sums.inliers) / n});
      if (sums.inliers < 3 || !(sums.weight > 0.0))
        return failed(result, "fewer than 3 weighted correspondences: the rigid motion is undetermined");
      // Umeyama 1991, eqs. (38)-(42) without scale: S = Σ w (q − μq)(p − μp)ᵀ / W = U D Vᵀ,
      // R = U diag(1, 1, det(U)det(V)) Vᵀ, t = μq − R μp (in anchored coordinates).
      const Vec3d mp = sums.p / sums.weight;
      const Vec3d mq = sums.q / sums.weight;
      const Mat3d S = sums.qp / sums.weight - mq * mp.transpose();
      if (!S.allFinite()) return failed(result, "non-finite correspondence sums");
      const Eigen::JacobiSVD<Mat3d> svd(S, Eigen::ComputeFullU | Eigen::ComputeFullV);
      const Vec3d sv = svd.singularValues();
      if (!(sv(1) > 1e-12 * sv(0)))
        return failed(result, "degenerate problem: the correspondences are collinear");
      Mat3d D = Mat3d::Identity();
      if (svd.matrixU().determinant() * svd.matrixV().determinant() < 0.0) D(2, 2) = -1.0;
      const Mat3d R = svd.matrixU() * D * svd.matrixV().transpose();
      const Vec3d t_anchored = mq - R * mp;
      // Back from anchored coordinates: x' = R (x − c) + t_a + c.
      Mat4d delta_T = Mat4d::Identity();
      delta_T.topLeftCorner<3, 3>() = R;
      delta_T.topRightCorner<3, 1>() = t_anchored + anchor - R * anchor;
      T = delta_T * T;
      if (!T.allFinite()) return failed(result, "the solver diverged (non-finite pose)");
      result.T_target_source = T;
      result.iterations = it + 1;
      sums = sum_pairs(T);
      // Convergence on the increment's own motion: rotation angle and the translation it gives
      // at the anchor (the correspondences' centroid region), not at the far-away origin.
      const double rotation = rotation_angle(R);
      const double translation = (t_anchored).norm();
      if (translation < o.translation_tolerance && rotation < o.rotation_tolerance) {
        result.converged = true;
        break;
      }
    }
    result.T_target_source = T;
    if (sums.inliers == 0) return failed(result, "no correspondences within max_correspondence_distance at the end");
    result.rmse = std::sqrt(sums.squared_error / static_cast<double>(sums.inliers));
    result.fitness = static_cast<double>(sums.inliers) / n;
    return result;
  } catch (const std::exception& e) {
    return failed(result, std::string("exception: ") + e.what());
  } catch (...) {
    return failed(result, "unknown exception");
  }
}

}  // namespace synthreg::reg
