// Camera models for omnidirectional, fisheye and rectified views: the unified
// model (Mei) with radial-tangential distortion, the double sphere model,
// pinhole-radtan, Kannala-Brandt (equidistant) and the enhanced unified
// model (EUCM). Each projects a point in the camera frame to a pixel and
// unprojects a pixel to a unit bearing, with analytic Jacobians, and reports
// (never returns NaN for) inputs outside its valid region.
//
// The models are templated on the scalar so that ceres::Jet can flow through
// Project (automatic differentiation in calib/); Unproject is meant for
// double. Parameter vectors follow Kalibr's camchain order (intrinsics, then
// distortion coefficients).
#pragma once

#include <Eigen/Core>
#include <Eigen/LU>
#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <string>
#include <string_view>
#include <type_traits>
#include <utility>
#include <variant>

namespace corral {

namespace camera_internal {

template <typename T>
bool IsFinite(const T& v) {
  using std::isfinite;
  return isfinite(v);
}

// The value of a double or of a ceres::Jet (its scalar part), for the
// validity bounds, which are not differentiated.
template <typename T>
double ToDouble(const T& v) {
  if constexpr (std::is_arithmetic_v<T>) {
    return static_cast<double>(v);
  } else {
    return v.a;
  }
}

// Radial-tangential (Brown-Conrady, OpenCV's k1, k2, p1, p2) distortion of a
// normalized point m = (mx, my):
//   md = m (1 + k1 r^2 + k2 r^4) + [2 p1 mx my + p2 (r^2 + 2 mx^2),
//                                   p1 (r^2 + 2 my^2) + 2 p2 mx my].
// k points at {k1, k2, p1, p2}.
// Always inlined: Undistort's Newton steps call it with the Jacobian, and
// out of line it cost the former Undistort a quarter of its time.
template <typename T>
[[gnu::always_inline]] inline Eigen::Matrix<T, 2, 1> Radtan(
    const T* k, const Eigen::Matrix<T, 2, 1>& m, Eigen::Matrix<T, 2, 2>* d_md_d_m = nullptr,
    Eigen::Matrix<T, 2, 4>* d_md_d_k = nullptr) {
  const T mx = m[0], my = m[1];
  const T mx2 = mx * mx, my2 = my * my, mxy = mx * my, r2 = mx2 + my2;
  const T radial = T(1) + k[0] * r2 + k[1] * r2 * r2;
  Eigen::Matrix<T, 2, 1> md;
  md[0] = mx * radial + T(2) * k[2] * mxy + k[3] * (r2 + T(2) * mx2);
  md[1] = my * radial + k[2] * (r2 + T(2) * my2) + T(2) * k[3] * mxy;
  if (d_md_d_m) {
    const T d_radial_d_r2 = k[0] + T(2) * k[1] * r2;
    (*d_md_d_m)(0, 0) = radial + T(2) * mx2 * d_radial_d_r2 + T(2) * k[2] * my + T(6) * k[3] * mx;
    (*d_md_d_m)(0, 1) = T(2) * mxy * d_radial_d_r2 + T(2) * k[2] * mx + T(2) * k[3] * my;
    (*d_md_d_m)(1, 0) = T(2) * mxy * d_radial_d_r2 + T(2) * k[2] * mx + T(2) * k[3] * my;
    (*d_md_d_m)(1, 1) = radial + T(2) * my2 * d_radial_d_r2 + T(6) * k[2] * my + T(2) * k[3] * mx;
  }
  if (d_md_d_k) {
    *d_md_d_k << mx * r2, mx * r2 * r2, T(2) * mxy, r2 + T(2) * mx2,  //
        my * r2, my * r2 * r2, r2 + T(2) * my2, T(2) * mxy;
  }
  return md;
}

// The largest r^2 = |m|^2 up to which the radial part r (1 + k1 r^2 + k2 r^4)
// increases (its derivative 1 + 3 k1 s + 5 k2 s^2, s = r^2, stays positive):
// beyond it the distortion folds over and cannot be inverted.
inline double RadtanMaxR2(double k1, double k2) {
  constexpr double kInf = std::numeric_limits<double>::infinity();
  const double a = 5 * k2, b = 3 * k1;
  if (a == 0) return b < 0 ? -1 / b : kInf;
  const double disc = b * b - 4 * a;
  if (disc < 0) return kInf;  // no real root: always increasing
  const double q = -0.5 * (b + std::copysign(std::sqrt(disc), b));
  double s = kInf;
  for (const double root : {q / a, 1 / q}) {  // the two roots of a s^2 + b s + 1
    if (root > 0 && root < s) s = root;
  }
  return s;
}

// Inverts Radtan by a Newton safeguarded at the start: converged when the
// residual |Radtan(m) - md| falls below 1e-13 max(1, |md|) (normalized
// units) or a step below 1e-8 max(1, |md|) within 20 steps, and m stays
// where the distortion is invertible (|m|^2 < max_r2). Undistort's fallback
// for the pixels its fast start does not converge from.
inline bool UndistortSafeguarded(const double* k, const Eigen::Vector2d& md, double max_r2,
                                 Eigen::Vector2d* m) {
  // Start from the radial-only inverse: rd = r (1 + k1 r^2 + k2 r^4) solved
  // for r by Newton safeguarded with bisection on [0, min(rd, fold)] or
  // [rd, fold] (the radial map increases up to the fold).
  const double rd = md.norm();
  double lo = 0, hi = std::min(std::sqrt(max_r2), 1e150);
  auto radial = [&](double r) { return r * (1 + k[0] * r * r + k[1] * r * r * r * r) - rd; };
  double r = std::min(rd, hi);
  const bool in_range = radial(hi) >= 0;
  if (!in_range) r = 0.999 * hi;  // beyond the radial range: tangential terms decide
  // Only a start for the 2D Newton below, which converges quadratically from
  // it: 1e-6 relative is enough (the tangential terms move m by more).
  for (int i = 0; i < 100 && in_range && hi - lo > 1e-16 * hi; ++i) {
    const double f = radial(r);
    if (std::abs(f) < 1e-6 * std::max(1e-3, rd)) break;
    (f > 0 ? hi : lo) = r;
    const double df = 1 + 3 * k[0] * r * r + 5 * k[1] * r * r * r * r;
    const double next = r - f / df;
    r = (df > 0 && next > lo && next < hi) ? next : 0.5 * (lo + hi);
  }
  Eigen::Vector2d x = rd > 0 ? Eigen::Vector2d(md * (r / rd)) : md;
  const double scale2 = std::max(1.0, md.squaredNorm());
  for (int i = 0; i < 20; ++i) {
    Eigen::Matrix2d d_md_d_m;
    const Eigen::Vector2d r = Radtan(k, x, &d_md_d_m) - md;
    if (!r.allFinite()) return false;
    const double det = d_md_d_m.determinant();
    if (!(std::abs(det) > 1e-12)) return false;
    const Eigen::Vector2d step = d_md_d_m.inverse() * r;
    x -= step;
    // Newton converges quadratically here: after a step of 1e-8 the error is
    // of order 1e-16, so the residual need not be evaluated once more.
    if (r.squaredNorm() < 1e-26 * scale2 || step.squaredNorm() < 1e-16 * scale2) {
      if (!x.allFinite() || x.squaredNorm() >= max_r2) return false;
      *m = x;
      return true;
    }
  }
  return false;
}

// Inverts Radtan: m with Radtan(m) = md and |m|^2 < max_r2, to the
// convergence rule of UndistortSafeguarded (residual below 1e-13 max(1,
// |md|) or a step below 1e-8 max(1, |md|)). Newton from the first-order
// inverse m0 = (md - tangential(md)) / radial(|md|^2), the step in scalars
// (with Eigen's 2-vectors and 2x2 inverse, 10-25% slower): 2-3 steps over
// the catadioptric image, 3-4 toward the edge of the EuRoC pinhole, where the
// safeguarded radial start took 2-4 bisection-Newton steps of its own before
// the same 2D Newton. Where this does not converge within 8 steps, or
// converges beyond the fold (a second preimage), or the Jacobian is
// singular, UndistortSafeguarded decides, so the pixels reported valid are
// those it accepts, plus any this one finds a preimage for to the same
// accuracy.
inline bool Undistort(const double* k, const Eigen::Vector2d& md, double max_r2,
                      Eigen::Vector2d* m) {
  const double k1 = k[0], k2 = k[1], p1 = k[2], p2 = k[3];
  const double ux = md[0], uy = md[1];
  const double s0 = ux * ux + uy * uy;
  const double scale2 = std::max(1.0, s0);
  // md = m radial(|m|^2) + tangential(m), solved with m = md on the right.
  const double inv_radial = 1 / (1 + s0 * (k1 + k2 * s0));
  double x = (ux - (2 * p1 * ux * uy + p2 * (s0 + 2 * ux * ux))) * inv_radial;
  double y = (uy - (p1 * (s0 + 2 * uy * uy) + 2 * p2 * ux * uy)) * inv_radial;
  for (int i = 0; i < 8; ++i) {
    Eigen::Matrix2d j;
    const Eigen::Vector2d d = Radtan(k, Eigen::Vector2d(x, y), &j);
    const double rx = d[0] - ux, ry = d[1] - uy;
    const double det = j(0, 0) * j(1, 1) - j(0, 1) * j(1, 0);
    const double inv_det = 1 / det;
    const double sx = (j(1, 1) * rx - j(0, 1) * ry) * inv_det;
    const double sy = (j(0, 0) * ry - j(1, 0) * rx) * inv_det;
    x -= sx;
    y -= sy;
    if (rx * rx + ry * ry < 1e-26 * scale2 || sx * sx + sy * sy < 1e-16 * scale2) {
      if (std::abs(det) > 1e-12 && std::isfinite(x) && std::isfinite(y) && x * x + y * y < max_r2) {
        *m = Eigen::Vector2d(x, y);
        return true;
      }
      break;
    }
  }
  return UndistortSafeguarded(k, md, max_r2, m);
}

}  // namespace camera_internal

// The unified camera model (Mei and Rives, ICRA 2007; OpenCV's cv::omnidir,
// Kalibr's omni-radtan). Parameters [xi, fu, fv, pu, pv, k1, k2, p1, p2]
// (xi >= 0, focal lengths and principal point in pixels):
//   m = (x, y) / (z + xi |p|),  md = Radtan(m),  px = (fu md_x + pu, fv md_y + pv).
// Valid points: z > -w |p| with w = xi for xi <= 1 and 1/xi beyond (where
// the sphere-to-plane map folds), and |m|^2 below the radtan fold.
template <typename Scalar>
class UnifiedCamera {
 public:
  static constexpr int kNumParams = 9;
  static constexpr std::string_view kName = "omni";
  using Vec2 = Eigen::Matrix<Scalar, 2, 1>;
  using Vec3 = Eigen::Matrix<Scalar, 3, 1>;
  using Params = Eigen::Matrix<Scalar, kNumParams, 1>;

  explicit UnifiedCamera(const Params& params) : params_(params) {}

  const Params& params() const { return params_; }

  // px [pixel] of point_in_cam [any unit]; false outside the valid region.
  bool Project(const Vec3& point_in_cam, Vec2* px, Eigen::Matrix<Scalar, 2, 3>* d_px_d_p = nullptr,
               Eigen::Matrix<Scalar, 2, kNumParams>* d_px_d_params = nullptr) const {
    using std::sqrt;
    const Scalar& xi = params_[0];
    const Scalar x = point_in_cam[0], y = point_in_cam[1], z = point_in_cam[2];
    const Scalar r2 = x * x + y * y + z * z;
    if (!camera_internal::IsFinite(r2) || !(r2 > Scalar(0)) || !(xi >= Scalar(0))) return false;
    const Scalar r = sqrt(r2);
    const Scalar w = xi <= Scalar(1) ? xi : Scalar(1) / xi;
    if (!(z > -w * r)) return false;
    const Scalar d = z + xi * r;
    const Vec2 m(x / d, y / d);
    if (!(m.squaredNorm() < Scalar(MaxR2()))) return false;
    Eigen::Matrix<Scalar, 2, 2> d_md_d_m;
    Eigen::Matrix<Scalar, 2, 4> d_md_d_k;
    const bool jacobians = d_px_d_p || d_px_d_params;
    const Vec2 md = camera_internal::Radtan(params_.data() + 5, m, jacobians ? &d_md_d_m : nullptr,
                                            d_px_d_params ? &d_md_d_k : nullptr);
    (*px)[0] = params_[1] * md[0] + params_[3];
    (*px)[1] = params_[2] * md[1] + params_[4];
    if (!jacobians) return true;
    const Eigen::DiagonalMatrix<Scalar, 2> f(params_[1], params_[2]);
    if (d_px_d_p) {
      // dm/dp = [I2 0] / d - m (dd/dp)^T / d, dd/dp = (xi x/r, xi y/r, 1 + xi z/r).
      const Vec3 d_d_d_p(xi * x / r, xi * y / r, Scalar(1) + xi * z / r);
      Eigen::Matrix<Scalar, 2, 3> d_m_d_p;
      d_m_d_p << Scalar(1), Scalar(0), Scalar(0), Scalar(0), Scalar(1), Scalar(0);
      d_m_d_p = (d_m_d_p - m * d_d_d_p.transpose()) / d;
      *d_px_d_p = f * d_md_d_m * d_m_d_p;
    }
    if (d_px_d_params) {
      d_px_d_params->setZero();
      d_px_d_params->col(0) = f * d_md_d_m * (-m * r / d);
      (*d_px_d_params)(0, 1) = md[0];
      (*d_px_d_params)(1, 2) = md[1];
      (*d_px_d_params)(0, 3) = Scalar(1);
      (*d_px_d_params)(1, 4) = Scalar(1);
      d_px_d_params->template rightCols<4>() = f * d_md_d_k;
    }
    return true;
  }

  // The unit bearing in the camera frame of px [pixel]; false when the pixel
  // has no valid preimage or the undistortion does not converge.
  bool Unproject(const Vec2& px, Vec3* bearing) const {
    const Scalar xi = params_[0];
    if (!px.allFinite() || !(xi >= 0)) return false;
    const Eigen::Vector2d md((px[0] - params_[3]) / params_[1], (px[1] - params_[4]) / params_[2]);
    Eigen::Vector2d m;
    if (!camera_internal::Undistort(params_.data() + 5, md, MaxR2(), &m)) return false;
    // Lift to the unit sphere: p = (k mx, k my, k - xi), k = (xi + sqrt(1 + (1 - xi^2) r^2)) / (1 +
    // r^2).
    const Scalar r2 = m.squaredNorm();
    const Scalar disc = Scalar(1) + (Scalar(1) - xi * xi) * r2;
    if (!(disc > 0)) return false;
    const Scalar k = (xi + std::sqrt(disc)) / (Scalar(1) + r2);
    const Vec3 p(k * m[0], k * m[1], k - xi);
    const Scalar w = xi <= 1 ? xi : 1 / xi;
    if (!(p[2] > -w)) return false;
    *bearing = p.normalized();
    return true;
  }

 private:
  // |m|^2 bound: the radtan fold, and for xi > 1 the sphere fold
  // |m|^2 < 1 / (xi^2 - 1).
  double MaxR2() const {
    const double xi = camera_internal::ToDouble(params_[0]);
    double max_r2 = camera_internal::RadtanMaxR2(camera_internal::ToDouble(params_[5]),
                                                 camera_internal::ToDouble(params_[6]));
    if (xi > 1) max_r2 = std::min(max_r2, 1 / (xi * xi - 1));
    return max_r2;
  }
  Params params_;
};

// The double sphere model (Usenko, Demmel, Cremers, 3DV 2018; Kalibr's ds).
// Parameters [xi, alpha, fu, fv, pu, pv] (xi in (-1, 1], alpha in [0, 1]):
//   d1 = |p|,  d2 = |(x, y, xi d1 + z)|,  s = alpha d2 + (1 - alpha)(xi d1 + z),
//   px = (fu x / s + pu, fv y / s + pv)                          (paper eq. 40-43)
// Valid points: z > -w2 d1 (eq. 45); valid pixels: r^2 <= 1 / (2 alpha - 1)
// when alpha > 1/2 (eq. 47).
template <typename Scalar>
class DoubleSphereCamera {
 public:
  static constexpr int kNumParams = 6;
  static constexpr std::string_view kName = "ds";
  using Vec2 = Eigen::Matrix<Scalar, 2, 1>;
  using Vec3 = Eigen::Matrix<Scalar, 3, 1>;
  using Params = Eigen::Matrix<Scalar, kNumParams, 1>;

  explicit DoubleSphereCamera(const Params& params) : params_(params) {}

  const Params& params() const { return params_; }

  // px [pixel] of point_in_cam; false outside the valid region.
  bool Project(const Vec3& point_in_cam, Vec2* px, Eigen::Matrix<Scalar, 2, 3>* d_px_d_p = nullptr,
               Eigen::Matrix<Scalar, 2, kNumParams>* d_px_d_params = nullptr) const {
    using std::sqrt;
    const Scalar &xi = params_[0], &alpha = params_[1];
    const Scalar x = point_in_cam[0], y = point_in_cam[1], z = point_in_cam[2];
    const Scalar d1_2 = x * x + y * y + z * z;
    if (!camera_internal::IsFinite(d1_2) || !(d1_2 > Scalar(0))) return false;
    if (!(alpha >= Scalar(0) && alpha <= Scalar(1) && xi > Scalar(-1) && xi <= Scalar(1))) {
      return false;
    }
    const Scalar d1 = sqrt(d1_2);
    const Scalar w1 =
        alpha <= Scalar(0.5) ? alpha / (Scalar(1) - alpha) : (Scalar(1) - alpha) / alpha;
    const Scalar w2 = (w1 + xi) / sqrt(Scalar(2) * w1 * xi + xi * xi + Scalar(1));
    if (!(z > -w2 * d1)) return false;
    const Scalar k = xi * d1 + z;
    const Scalar d2 = sqrt(x * x + y * y + k * k);
    const Scalar s = alpha * d2 + (Scalar(1) - alpha) * k;
    if (!(s > Scalar(0))) return false;
    const Scalar mx = x / s, my = y / s;
    (*px)[0] = params_[2] * mx + params_[4];
    (*px)[1] = params_[3] * my + params_[5];
    if (d_px_d_p) {
      // ds/dp = alpha dd2/dp + (1 - alpha) dk/dp, dk/dp = xi p / d1 + e_z,
      // dd2/dp = ((x, y, 0) + k dk/dp) / d2.
      const Vec3 d_k_d_p = xi * point_in_cam / d1 + Vec3(Scalar(0), Scalar(0), Scalar(1));
      const Vec3 d_d2_d_p = (Vec3(x, y, Scalar(0)) + k * d_k_d_p) / d2;
      const Vec3 d_s_d_p = alpha * d_d2_d_p + (Scalar(1) - alpha) * d_k_d_p;
      d_px_d_p->row(0) = -params_[2] * mx / s * d_s_d_p.transpose();
      d_px_d_p->row(1) = -params_[3] * my / s * d_s_d_p.transpose();
      (*d_px_d_p)(0, 0) += params_[2] / s;
      (*d_px_d_p)(1, 1) += params_[3] / s;
    }
    if (d_px_d_params) {
      const Scalar d_s_d_xi = alpha * k * d1 / d2 + (Scalar(1) - alpha) * d1;
      const Scalar d_s_d_alpha = d2 - k;
      d_px_d_params->setZero();
      (*d_px_d_params)(0, 0) = -params_[2] * mx / s * d_s_d_xi;
      (*d_px_d_params)(1, 0) = -params_[3] * my / s * d_s_d_xi;
      (*d_px_d_params)(0, 1) = -params_[2] * mx / s * d_s_d_alpha;
      (*d_px_d_params)(1, 1) = -params_[3] * my / s * d_s_d_alpha;
      (*d_px_d_params)(0, 2) = mx;
      (*d_px_d_params)(1, 3) = my;
      (*d_px_d_params)(0, 4) = Scalar(1);
      (*d_px_d_params)(1, 5) = Scalar(1);
    }
    return true;
  }

  // The unit bearing of px [pixel] (paper eq. 46-50); false outside the
  // valid pixel region.
  bool Unproject(const Vec2& px, Vec3* bearing) const {
    const Scalar xi = params_[0], alpha = params_[1];
    if (!px.allFinite() || !(alpha >= 0 && alpha <= 1 && xi > -1 && xi <= 1)) return false;
    const Scalar mx = (px[0] - params_[4]) / params_[2];
    const Scalar my = (px[1] - params_[5]) / params_[3];
    const Scalar r2 = mx * mx + my * my;
    const Scalar disc1 = 1 - (2 * alpha - 1) * r2;
    if (!(disc1 >= 0)) return false;
    const Scalar mz = (1 - alpha * alpha * r2) / (alpha * std::sqrt(disc1) + 1 - alpha);
    const Scalar disc2 = mz * mz + (1 - xi * xi) * r2;
    if (!(disc2 >= 0)) return false;
    const Scalar k = (mz * xi + std::sqrt(disc2)) / (mz * mz + r2);
    const Vec3 p(k * mx, k * my, k * mz - xi);
    // Only pixels whose preimage projects back to them: the point must lie in
    // the valid region of Project (eq. 45).
    const Scalar w1 = alpha <= 0.5 ? alpha / (1 - alpha) : (1 - alpha) / alpha;
    const Scalar w2 = (w1 + xi) / std::sqrt(2 * w1 * xi + xi * xi + 1);
    const Scalar norm = p.norm();
    if (!(norm > 0) || !(p[2] > -w2 * norm)) return false;
    *bearing = p / norm;
    return true;
  }

 private:
  Params params_;
};

// The pinhole model with radial-tangential distortion (rectified or narrow
// views; Kalibr's pinhole-radtan). Parameters [fu, fv, pu, pv, k1, k2, p1, p2]:
//   m = (x, y) / z,  md = Radtan(m),  px = (fu md_x + pu, fv md_y + pv).
// Valid points: z > 0 and |m|^2 below the radtan fold.
template <typename Scalar>
class PinholeRadtanCamera {
 public:
  static constexpr int kNumParams = 8;
  static constexpr std::string_view kName = "pinhole";
  using Vec2 = Eigen::Matrix<Scalar, 2, 1>;
  using Vec3 = Eigen::Matrix<Scalar, 3, 1>;
  using Params = Eigen::Matrix<Scalar, kNumParams, 1>;

  explicit PinholeRadtanCamera(const Params& params) : params_(params) {}

  const Params& params() const { return params_; }

  // px [pixel] of point_in_cam; false outside the valid region.
  bool Project(const Vec3& point_in_cam, Vec2* px, Eigen::Matrix<Scalar, 2, 3>* d_px_d_p = nullptr,
               Eigen::Matrix<Scalar, 2, kNumParams>* d_px_d_params = nullptr) const {
    const Scalar x = point_in_cam[0], y = point_in_cam[1], z = point_in_cam[2];
    if (!camera_internal::IsFinite(Scalar(x + y + z)) || !(z > Scalar(0))) return false;
    const Vec2 m(x / z, y / z);
    if (!(m.squaredNorm() <
          Scalar(camera_internal::RadtanMaxR2(camera_internal::ToDouble(params_[4]),
                                              camera_internal::ToDouble(params_[5]))))) {
      return false;
    }
    Eigen::Matrix<Scalar, 2, 2> d_md_d_m;
    Eigen::Matrix<Scalar, 2, 4> d_md_d_k;
    const bool jacobians = d_px_d_p || d_px_d_params;
    const Vec2 md = camera_internal::Radtan(params_.data() + 4, m, jacobians ? &d_md_d_m : nullptr,
                                            d_px_d_params ? &d_md_d_k : nullptr);
    (*px)[0] = params_[0] * md[0] + params_[2];
    (*px)[1] = params_[1] * md[1] + params_[3];
    if (!jacobians) return true;
    const Eigen::DiagonalMatrix<Scalar, 2> f(params_[0], params_[1]);
    if (d_px_d_p) {
      Eigen::Matrix<Scalar, 2, 3> d_m_d_p;
      d_m_d_p << Scalar(1) / z, Scalar(0), -m[0] / z, Scalar(0), Scalar(1) / z, -m[1] / z;
      *d_px_d_p = f * d_md_d_m * d_m_d_p;
    }
    if (d_px_d_params) {
      d_px_d_params->setZero();
      (*d_px_d_params)(0, 0) = md[0];
      (*d_px_d_params)(1, 1) = md[1];
      (*d_px_d_params)(0, 2) = Scalar(1);
      (*d_px_d_params)(1, 3) = Scalar(1);
      d_px_d_params->template rightCols<4>() = f * d_md_d_k;
    }
    return true;
  }

  // The unit bearing of px [pixel]; false when the undistortion does not
  // converge or leaves the valid region.
  bool Unproject(const Vec2& px, Vec3* bearing) const {
    if (!px.allFinite()) return false;
    const Eigen::Vector2d md((px[0] - params_[2]) / params_[0], (px[1] - params_[3]) / params_[1]);
    Eigen::Vector2d m;
    const double max_r2 = camera_internal::RadtanMaxR2(params_[4], params_[5]);
    if (!camera_internal::Undistort(params_.data() + 4, md, max_r2, &m)) return false;
    *bearing = Vec3(m[0], m[1], 1).normalized();
    return true;
  }

 private:
  Params params_;
};

namespace camera_internal {

// Kannala-Brandt's radial map d(theta) = theta (1 + k1 theta^2 + k2 theta^4
// + k3 theta^6 + k4 theta^8) and its derivative d'(theta) = 1 + 3 k1 theta^2
// + 5 k2 theta^4 + 7 k3 theta^6 + 9 k4 theta^8 (Kannala and Brandt, PAMI
// 2006, eq. 6). k points at {k1, k2, k3, k4}.
template <typename T>
T KannalaBrandtRadius(const T* k, const T& theta) {
  const T t2 = theta * theta;
  return theta * (T(1) + t2 * (k[0] + t2 * (k[1] + t2 * (k[2] + t2 * k[3]))));
}

template <typename T>
T KannalaBrandtSlope(const T* k, const T& theta) {
  const T t2 = theta * theta;
  return T(1) + t2 * (T(3) * k[0] + t2 * (T(5) * k[1] + t2 * (T(7) * k[2] + t2 * T(9) * k[3])));
}

// The largest angle from the optical axis [rad] up to which d(theta)
// increases: the first zero of d' in (0, pi], else pi. Beyond it the lens
// map folds over (two angles share a radius) and cannot be inverted. The
// zero is bracketed on a grid of 256 steps over [0, pi] and bisected to
// 1e-15 rad.
inline double KannalaBrandtMaxTheta(const double* k) {
  constexpr int kSteps = 256;
  double lo = 0;
  for (int i = 1; i <= kSteps; ++i) {
    const double hi = std::numbers::pi * i / kSteps;
    if (KannalaBrandtSlope(k, hi) > 0) {
      lo = hi;
      continue;
    }
    double a = lo, b = hi;
    for (int j = 0; j < 60 && b - a > 1e-15; ++j) {  // 60 halvings of pi / 256 reach round-off
      const double mid = 0.5 * (a + b);
      (KannalaBrandtSlope(k, mid) > 0 ? a : b) = mid;
    }
    return a;
  }
  return std::numbers::pi;
}

}  // namespace camera_internal

// The Kannala-Brandt (equidistant) fisheye model (Kannala and Brandt, PAMI
// 2006; Kalibr's pinhole + equidistant, OpenCV's cv::fisheye, Basalt's kb4).
// Parameters [fu, fv, pu, pv, k1, k2, k3, k4]:
//   theta = atan2(|(x, y)|, z),  d = theta (1 + k1 theta^2 + ... + k4 theta^8),
//   px = (fu d x / |(x, y)| + pu, fv d y / |(x, y)| + pv).
// Valid points: theta below the first fold of d (KannalaBrandtMaxTheta, at
// most pi); valid pixels: those with a radius d(theta) reached below it.
template <typename Scalar>
class KannalaBrandtCamera {
 public:
  static constexpr int kNumParams = 8;
  static constexpr std::string_view kName = "kb";
  using Vec2 = Eigen::Matrix<Scalar, 2, 1>;
  using Vec3 = Eigen::Matrix<Scalar, 3, 1>;
  using Params = Eigen::Matrix<Scalar, kNumParams, 1>;

  explicit KannalaBrandtCamera(const Params& params) : params_(params) {
    const double k[4] = {camera_internal::ToDouble(params[4]), camera_internal::ToDouble(params[5]),
                         camera_internal::ToDouble(params[6]),
                         camera_internal::ToDouble(params[7])};
    max_theta_ = camera_internal::KannalaBrandtMaxTheta(k);
  }

  const Params& params() const { return params_; }

  // The angle from the optical axis [rad] below which points project.
  double MaxTheta() const { return max_theta_; }

  // px [pixel] of point_in_cam; false outside the valid region.
  bool Project(const Vec3& point_in_cam, Vec2* px, Eigen::Matrix<Scalar, 2, 3>* d_px_d_p = nullptr,
               Eigen::Matrix<Scalar, 2, kNumParams>* d_px_d_params = nullptr) const {
    using std::atan2;
    using std::sqrt;
    const Scalar x = point_in_cam[0], y = point_in_cam[1], z = point_in_cam[2];
    const Scalar r2 = x * x + y * y;
    const Scalar rho2 = r2 + z * z;
    if (!camera_internal::IsFinite(rho2) || !(rho2 > Scalar(0))) return false;
    const Scalar* k = params_.data() + 4;
    const Scalar &fu = params_[0], &fv = params_[1];
    if (!(r2 > Scalar(1e-24) * rho2)) {
      // On the axis (theta < 1e-12 rad): d / r = 1 / z to within theta^2,
      // the pinhole's projection and Jacobian; the k terms' derivatives
      // vanish there.
      if (!(z > Scalar(0))) return false;
      const Scalar mx = x / z, my = y / z;
      (*px)[0] = fu * mx + params_[2];
      (*px)[1] = fv * my + params_[3];
      if (d_px_d_p) {
        *d_px_d_p << fu / z, Scalar(0), -fu * mx / z, Scalar(0), fv / z, -fv * my / z;
      }
      if (d_px_d_params) {
        d_px_d_params->setZero();
        (*d_px_d_params)(0, 0) = mx;
        (*d_px_d_params)(1, 1) = my;
        (*d_px_d_params)(0, 2) = Scalar(1);
        (*d_px_d_params)(1, 3) = Scalar(1);
      }
      return true;
    }
    const Scalar r = sqrt(r2);
    const Scalar theta = atan2(r, z);
    if (!(theta < Scalar(max_theta_))) return false;
    const Scalar d = camera_internal::KannalaBrandtRadius(k, theta);
    const Scalar g = d / r;  // [1 / unit of p]
    const Scalar mx = g * x, my = g * y;
    (*px)[0] = fu * mx + params_[2];
    (*px)[1] = fv * my + params_[3];
    if (d_px_d_p) {
      // dtheta/dp = (z x / r, z y / r, -r) / rho^2, so with
      // a = (d' z / rho^2 - g) / r^2: dg/dp = (a x, a y, -d' / rho^2).
      const Scalar d_slope = camera_internal::KannalaBrandtSlope(k, theta);
      const Scalar a = (d_slope * z / rho2 - g) / r2;
      const Scalar d_g_d_z = -d_slope / rho2;
      *d_px_d_p << fu * (g + a * x * x), fu * a * x * y, fu * x * d_g_d_z,  //
          fv * a * x * y, fv * (g + a * y * y), fv * y * d_g_d_z;
    }
    if (d_px_d_params) {
      d_px_d_params->setZero();
      (*d_px_d_params)(0, 0) = mx;
      (*d_px_d_params)(1, 1) = my;
      (*d_px_d_params)(0, 2) = Scalar(1);
      (*d_px_d_params)(1, 3) = Scalar(1);
      const Scalar t2 = theta * theta;
      Scalar power = theta * t2;  // theta^3, theta^5, theta^7, theta^9
      for (int i = 0; i < 4; ++i) {
        (*d_px_d_params)(0, 4 + i) = fu * x / r * power;
        (*d_px_d_params)(1, 4 + i) = fv * y / r * power;
        power *= t2;
      }
    }
    return true;
  }

  // The unit bearing of px [pixel]: d(theta) = |md| solved for theta in
  // [0, MaxTheta) by Newton safeguarded with bisection (d increases there),
  // to 1e-15 rad; false when |md| is beyond d(MaxTheta).
  bool Unproject(const Vec2& px, Vec3* bearing) const {
    if (!px.allFinite()) return false;
    const Eigen::Vector2d md((px[0] - params_[2]) / params_[0], (px[1] - params_[3]) / params_[1]);
    const double rd = md.norm();
    if (!std::isfinite(rd)) return false;
    if (rd == 0) {
      *bearing = Vec3(0, 0, 1);
      return true;
    }
    const double* k = params_.data() + 4;
    double lo = 0, hi = max_theta_;
    if (!(camera_internal::KannalaBrandtRadius(k, hi) > rd)) return false;
    double theta = std::min(rd, 0.5 * hi);
    for (int i = 0; i < 100; ++i) {
      const double f = camera_internal::KannalaBrandtRadius(k, theta) - rd;
      if (f == 0) break;
      (f > 0 ? hi : lo) = theta;
      const double slope = camera_internal::KannalaBrandtSlope(k, theta);
      double next = theta - f / slope;
      if (!(slope > 0 && next > lo && next < hi)) next = 0.5 * (lo + hi);
      const double step = std::abs(next - theta);
      theta = next;
      if (step < 1e-15 || hi - lo < 1e-15) break;
    }
    if (!(theta < max_theta_)) return false;
    const double s = std::sin(theta) / rd;
    *bearing = Vec3(s * md[0], s * md[1], std::cos(theta));
    return true;
  }

 private:
  Params params_;
  double max_theta_;  // [rad]
};

// The enhanced unified camera model (Khomutenko, Garcia and Martinet, RA-L
// 2016; Kalibr's and Basalt's eucm). Parameters [alpha, beta, fu, fv, pu,
// pv] (alpha in [0, 1], beta > 0):
//   d = sqrt(beta (x^2 + y^2) + z^2),  s = alpha d + (1 - alpha) z,
//   px = (fu x / s + pu, fv y / s + pv).
// It is the unified model with xi = alpha / (1 - alpha) on an ellipsoid
// (beta = 1: the sphere). Valid points: z > -w d with w = alpha / (1 -
// alpha) for alpha <= 1/2 (where s reaches 0) and (1 - alpha) / alpha
// beyond (where the projection folds); valid pixels: r^2 <= 1 / (beta (2
// alpha - 1)) when alpha > 1/2.
template <typename Scalar>
class EucmCamera {
 public:
  static constexpr int kNumParams = 6;
  static constexpr std::string_view kName = "eucm";
  using Vec2 = Eigen::Matrix<Scalar, 2, 1>;
  using Vec3 = Eigen::Matrix<Scalar, 3, 1>;
  using Params = Eigen::Matrix<Scalar, kNumParams, 1>;

  explicit EucmCamera(const Params& params) : params_(params) {}

  const Params& params() const { return params_; }

  // px [pixel] of point_in_cam; false outside the valid region.
  bool Project(const Vec3& point_in_cam, Vec2* px, Eigen::Matrix<Scalar, 2, 3>* d_px_d_p = nullptr,
               Eigen::Matrix<Scalar, 2, kNumParams>* d_px_d_params = nullptr) const {
    using std::sqrt;
    const Scalar &alpha = params_[0], &beta = params_[1];
    const Scalar x = point_in_cam[0], y = point_in_cam[1], z = point_in_cam[2];
    const Scalar r2 = x * x + y * y;
    if (!camera_internal::IsFinite(Scalar(r2 + z * z)) || !(r2 + z * z > Scalar(0))) return false;
    if (!(alpha >= Scalar(0) && alpha <= Scalar(1) && beta > Scalar(0))) return false;
    const Scalar d = sqrt(beta * r2 + z * z);
    if (!(z > -W() * d)) return false;
    const Scalar s = alpha * d + (Scalar(1) - alpha) * z;
    if (!(s > Scalar(0))) return false;
    const Scalar mx = x / s, my = y / s;
    (*px)[0] = params_[2] * mx + params_[4];
    (*px)[1] = params_[3] * my + params_[5];
    if (d_px_d_p) {
      // ds/dp = alpha (beta x, beta y, z) / d + (0, 0, 1 - alpha).
      const Vec3 d_s_d_p =
          alpha * Vec3(beta * x, beta * y, z) / d + Vec3(Scalar(0), Scalar(0), Scalar(1) - alpha);
      d_px_d_p->row(0) = -params_[2] * mx / s * d_s_d_p.transpose();
      d_px_d_p->row(1) = -params_[3] * my / s * d_s_d_p.transpose();
      (*d_px_d_p)(0, 0) += params_[2] / s;
      (*d_px_d_p)(1, 1) += params_[3] / s;
    }
    if (d_px_d_params) {
      const Scalar d_s_d_alpha = d - z;
      const Scalar d_s_d_beta = alpha * r2 / (Scalar(2) * d);
      d_px_d_params->setZero();
      (*d_px_d_params)(0, 0) = -params_[2] * mx / s * d_s_d_alpha;
      (*d_px_d_params)(1, 0) = -params_[3] * my / s * d_s_d_alpha;
      (*d_px_d_params)(0, 1) = -params_[2] * mx / s * d_s_d_beta;
      (*d_px_d_params)(1, 1) = -params_[3] * my / s * d_s_d_beta;
      (*d_px_d_params)(0, 2) = mx;
      (*d_px_d_params)(1, 3) = my;
      (*d_px_d_params)(0, 4) = Scalar(1);
      (*d_px_d_params)(1, 5) = Scalar(1);
    }
    return true;
  }

  // The unit bearing of px [pixel]: with m = (px - p) / f and r^2 = |m|^2,
  //   mz = (1 - beta alpha^2 r^2) / (alpha sqrt(1 - (2 alpha - 1) beta r^2) + 1 - alpha),
  // the root of alpha d + (1 - alpha) z = 1 at (mx, my); false outside the
  // valid pixel region or when (mx, my, mz) is not a valid point.
  bool Unproject(const Vec2& px, Vec3* bearing) const {
    const Scalar alpha = params_[0], beta = params_[1];
    if (!px.allFinite() || !(alpha >= 0 && alpha <= 1 && beta > 0)) return false;
    const Scalar mx = (px[0] - params_[4]) / params_[2];
    const Scalar my = (px[1] - params_[5]) / params_[3];
    const Scalar r2 = mx * mx + my * my;
    const Scalar disc = 1 - (2 * alpha - 1) * beta * r2;
    if (!(disc >= 0) || !std::isfinite(r2)) return false;
    const Scalar mz = (1 - beta * alpha * alpha * r2) / (alpha * std::sqrt(disc) + 1 - alpha);
    const Vec3 p(mx, my, mz);
    const Scalar d = std::sqrt(beta * r2 + mz * mz);
    const Scalar norm = p.norm();
    if (!(norm > 0) || !std::isfinite(norm) || !(mz > -W() * d)) return false;
    *bearing = p / norm;
    return true;
  }

 private:
  // The bound of the valid points, z > -w d.
  Scalar W() const {
    const Scalar& alpha = params_[0];
    return alpha <= Scalar(0.5) ? alpha / (Scalar(1) - alpha) : (Scalar(1) - alpha) / alpha;
  }
  Params params_;
};

// One of the models with its image size: what a camchain entry holds.
using CameraModel =
    std::variant<UnifiedCamera<double>, DoubleSphereCamera<double>, PinholeRadtanCamera<double>,
                 KannalaBrandtCamera<double>, EucmCamera<double>>;

// What a calibration knows of its own accuracy, as `corral calibrate` writes
// it into a camchain or sensor.yaml (docs/design.md, Formats).
struct CameraCalibration {
  // RMS reprojection residual of the fit over its inlier corners [pixel];
  // negative when the file gives none.
  double rms_px = -1;
  // Covariance of the model's parameter vector (Camera::Params(), Kalibr's
  // order) [units of the parameters squared]: square, symmetric, positive
  // semidefinite; 0 x 0 when the file gives none.
  Eigen::MatrixXd covariance;

  bool operator==(const CameraCalibration& other) const {
    return rms_px == other.rms_px && covariance.rows() == other.covariance.rows() &&
           covariance.cols() == other.covariance.cols() && covariance == other.covariance;
  }
};

// The RMS residual [pixel] assumed for a camera whose file gives none: what
// the best calibrations of real fisheye lenses reach (0.1 px: Kannala-Brandt
// on ocamcalib's 180 deg Fisheye2), so a file without the key is trusted to
// the detector's own corner noise plus that much and no better.
inline constexpr double kDefaultCalibrationRmsPx = 0.1;

struct Camera {
  Camera() = default;
  Camera(CameraModel model_in, int width_in, int height_in, CameraCalibration calibration_in = {})
      : model(std::move(model_in)),
        width(width_in),
        height(height_in),
        calibration(std::move(calibration_in)) {}

  CameraModel model = UnifiedCamera<double>(UnifiedCamera<double>::Params::Zero());
  int width = 0;   // [pixel]; 0 when unknown
  int height = 0;  // [pixel]; 0 when unknown
  CameraCalibration calibration;

  // As the model's Project, without Jacobians.
  bool Project(const Eigen::Vector3d& point_in_cam, Eigen::Vector2d* px) const;
  // As the model's Project with both Jacobians: d_px_d_p (2 x 3) and
  // d_px_d_params (2 x Params().size()); either may be null.
  bool ProjectWithJacobians(const Eigen::Vector3d& point_in_cam, Eigen::Vector2d* px,
                            Eigen::Matrix<double, 2, 3>* d_px_d_p,
                            Eigen::MatrixXd* d_px_d_params) const;
  // As the model's Unproject.
  bool Unproject(const Eigen::Vector2d& px, Eigen::Vector3d* bearing) const;
  // The model's short name, as `corral calibrate --model` takes it: "omni",
  // "ds", "pinhole" (pinhole-radtan), "kb" (Kalibr's pinhole + equidistant)
  // or "eucm". Kalibr's camera_model is the same but for kb.
  std::string_view ModelName() const;
  // The model's parameter vector (Kalibr's order).
  Eigen::VectorXd Params() const;
};

// The pixel covariance [pixel^2] that the camera's calibration adds at the
// image of point_in_cam: rms^2 I + J Sigma J^T, with rms the calibration's
// RMS residual (kDefaultCalibrationRmsPx when unknown), Sigma its parameter
// covariance (none when unknown) and J = d px / d params at the point. The
// residual stands for what the model leaves unexplained on the board, J
// Sigma J^T for how well the views determine the parameters at that ray
// (larger where the board was never seen). False when the point does not
// project; d_px_d_p, when given, receives the projection's Jacobian there.
bool CalibrationPixelCovariance(const Camera& camera, const Eigen::Vector3d& point_in_cam,
                                Eigen::Matrix2d* covariance,
                                Eigen::Matrix<double, 2, 3>* d_px_d_p = nullptr);

// Whether `calibration` fits a camera with `num_params` parameters: rms_px
// finite (or negative: unknown), the covariance empty or num_params square
// with finite entries, no negative variance, symmetric to 1e-9 of the
// largest variance and positive semidefinite to that tolerance; else says
// which and why ("intrinsics_covariance[2][2] = -1: a variance must be >= 0").
bool CalibrationValid(const CameraCalibration& calibration, int num_params, std::string* error);

// Whether the parameters describe a camera (finite, positive focal lengths;
// omni: xi >= 0; ds: xi in (-1, 1], alpha in [0, 1]; eucm: alpha in [0, 1],
// beta > 0; kb: any finite k1..k4, the valid field of view being where d
// increases); else says why.
bool ParamsValid(const CameraModel& model, std::string* error);

}  // namespace corral
