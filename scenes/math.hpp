#pragma once
// The little linear algebra the scene author needs: double-precision vectors, unit
// quaternions and affine transforms. Kept local so the author program depends on nothing
// but the standard library, stb and nlohmann_json.
#include <cmath>
#include <numbers>

namespace author {

inline constexpr double kPi = std::numbers::pi;

/// Degrees to radians, for readable scene code.
constexpr double deg(double degrees) { return degrees * kPi / 180.0; }

struct Vec2 {
  double x = 0.0;
  double y = 0.0;
};

struct Vec3 {
  double x = 0.0;
  double y = 0.0;
  double z = 0.0;

  constexpr Vec3 operator+(const Vec3& o) const { return {x + o.x, y + o.y, z + o.z}; }
  constexpr Vec3 operator-(const Vec3& o) const { return {x - o.x, y - o.y, z - o.z}; }
  constexpr Vec3 operator-() const { return {-x, -y, -z}; }
  constexpr Vec3 operator*(double s) const { return {x * s, y * s, z * s}; }
  constexpr Vec3 operator/(double s) const { return {x / s, y / s, z / s}; }
  constexpr Vec3& operator+=(const Vec3& o) {
    x += o.x;
    y += o.y;
    z += o.z;
    return *this;
  }
};

constexpr Vec3 operator*(double s, const Vec3& v) { return v * s; }
constexpr double dot(const Vec3& a, const Vec3& b) { return a.x * b.x + a.y * b.y + a.z * b.z; }
constexpr Vec3 cross(const Vec3& a, const Vec3& b) {
  return {a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x};
}
inline double length(const Vec3& v) { return std::sqrt(dot(v, v)); }
/// Unit vector along v; the zero vector maps to +Y so that degenerate normals stay valid.
inline Vec3 normalize(const Vec3& v) {
  const double n = length(v);
  return n > 0.0 ? v / n : Vec3{0.0, 1.0, 0.0};
}
/// Component-wise product (colours, non-uniform scales).
constexpr Vec3 mul(const Vec3& a, const Vec3& b) { return {a.x * b.x, a.y * b.y, a.z * b.z}; }
constexpr Vec3 lerp(const Vec3& a, const Vec3& b, double t) { return a + (b - a) * t; }

/// Unit quaternion, stored as glTF writes it: (x, y, z, w).
struct Quat {
  double x = 0.0;
  double y = 0.0;
  double z = 0.0;
  double w = 1.0;

  static Quat axis_angle(const Vec3& axis, double angle) {
    const Vec3 a = normalize(axis);
    const double s = std::sin(0.5 * angle);
    return {a.x * s, a.y * s, a.z * s, std::cos(0.5 * angle)};
  }
  static Quat rot_x(double angle) { return axis_angle({1, 0, 0}, angle); }
  static Quat rot_y(double angle) { return axis_angle({0, 1, 0}, angle); }
  static Quat rot_z(double angle) { return axis_angle({0, 0, 1}, angle); }

  /// Hamilton product: (a * b) rotates by b first, then by a.
  Quat operator*(const Quat& b) const {
    return {w * b.x + x * b.w + y * b.z - z * b.y, w * b.y - x * b.z + y * b.w + z * b.x,
            w * b.z + x * b.y - y * b.x + z * b.w, w * b.w - x * b.x - y * b.y - z * b.z};
  }
  [[nodiscard]] bool is_identity() const { return x == 0.0 && y == 0.0 && z == 0.0 && w == 1.0; }
};

/// Affine map p -> M p + t, with M row-major.
struct Affine {
  double m[3][3] = {{1, 0, 0}, {0, 1, 0}, {0, 0, 1}};
  Vec3 t;

  static Affine translation(const Vec3& offset) {
    Affine a;
    a.t = offset;
    return a;
  }
  static Affine scaling(const Vec3& s) {
    Affine a;
    a.m[0][0] = s.x;
    a.m[1][1] = s.y;
    a.m[2][2] = s.z;
    return a;
  }
  static Affine rotation(const Quat& q) {
    Affine a;
    const double xx = q.x * q.x, yy = q.y * q.y, zz = q.z * q.z;
    const double xy = q.x * q.y, xz = q.x * q.z, yz = q.y * q.z;
    const double wx = q.w * q.x, wy = q.w * q.y, wz = q.w * q.z;
    a.m[0][0] = 1 - 2 * (yy + zz);
    a.m[0][1] = 2 * (xy - wz);
    a.m[0][2] = 2 * (xz + wy);
    a.m[1][0] = 2 * (xy + wz);
    a.m[1][1] = 1 - 2 * (xx + zz);
    a.m[1][2] = 2 * (yz - wx);
    a.m[2][0] = 2 * (xz - wy);
    a.m[2][1] = 2 * (yz + wx);
    a.m[2][2] = 1 - 2 * (xx + yy);
    return a;
  }
  /// translation * rotation * scale, the glTF TRS order.
  static Affine trs(const Vec3& translation_, const Quat& rotation_ = {}, const Vec3& scale_ = {1, 1, 1}) {
    return Affine::translation(translation_) * Affine::rotation(rotation_) * Affine::scaling(scale_);
  }

  [[nodiscard]] Vec3 linear(const Vec3& v) const {
    return {m[0][0] * v.x + m[0][1] * v.y + m[0][2] * v.z, m[1][0] * v.x + m[1][1] * v.y + m[1][2] * v.z,
            m[2][0] * v.x + m[2][1] * v.y + m[2][2] * v.z};
  }
  [[nodiscard]] Vec3 point(const Vec3& p) const { return linear(p) + t; }
  /// Maps a normal with the cofactor matrix det(M) M^-T, then normalises. Scenes use no
  /// mirroring transforms, so det(M) > 0 and this is the usual inverse transpose.
  [[nodiscard]] Vec3 normal(const Vec3& n) const {
    const Vec3 c0{m[0][0], m[1][0], m[2][0]};
    const Vec3 c1{m[0][1], m[1][1], m[2][1]};
    const Vec3 c2{m[0][2], m[1][2], m[2][2]};
    const Vec3 r0 = cross(c1, c2), r1 = cross(c2, c0), r2 = cross(c0, c1);
    return normalize(Vec3{r0.x * n.x + r1.x * n.y + r2.x * n.z, r0.y * n.x + r1.y * n.y + r2.y * n.z,
                          r0.z * n.x + r1.z * n.y + r2.z * n.z});
  }

  Affine operator*(const Affine& b) const {
    Affine r;
    for (int i = 0; i < 3; ++i) {
      for (int j = 0; j < 3; ++j) {
        r.m[i][j] = m[i][0] * b.m[0][j] + m[i][1] * b.m[1][j] + m[i][2] * b.m[2][j];
      }
    }
    r.t = point(b.t);
    return r;
  }
};

}  // namespace author
