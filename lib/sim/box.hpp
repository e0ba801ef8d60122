#pragma once
/// The periodic simulation box with Lees–Edwards boundaries: the ONE place where a pair
/// separation across the sheared boundary is computed.
///
/// Convention (LF_DEM's, see units.hpp): flow x, gradient z. The image of the box above
/// (z + Lz) is displaced by `shift = strain * Lz` along x (wrapped into [0, Lx)) and moves with
/// +gammadot Lz e_x. Because the simulator works with NON-AFFINE velocities
/// U' = U - gammadot z e_x, the velocity jump across the boundary never appears explicitly: the
/// affine relative velocity of a pair is gammadot * r_z e_x with r the minimum-image separation.
#include <cmath>

namespace shearrev::sim {

struct Vec3 {
  double x = 0.0;
  double y = 0.0;
  double z = 0.0;
};
inline Vec3 operator+(const Vec3& a, const Vec3& b) { return {a.x + b.x, a.y + b.y, a.z + b.z}; }
inline Vec3 operator-(const Vec3& a, const Vec3& b) { return {a.x - b.x, a.y - b.y, a.z - b.z}; }
inline Vec3 operator*(double s, const Vec3& a) { return {s * a.x, s * a.y, s * a.z}; }
inline double dot(const Vec3& a, const Vec3& b) { return a.x * b.x + a.y * b.y + a.z * b.z; }
inline Vec3 cross(const Vec3& a, const Vec3& b) {
  return {a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x};
}
inline double norm(const Vec3& a) { return std::sqrt(dot(a, a)); }

class LeesEdwardsBox {
 public:
  LeesEdwardsBox() = default;
  LeesEdwardsBox(double lx, double ly, double lz) : lx_(lx), ly_(ly), lz_(lz) {}

  [[nodiscard]] double lx() const { return lx_; }
  [[nodiscard]] double ly() const { return ly_; }
  [[nodiscard]] double lz() const { return lz_; }
  [[nodiscard]] double volume() const { return lx_ * ly_ * lz_; }
  /// Accumulated signed box strain (the LE shift is strain * Lz modulo Lx).
  [[nodiscard]] double strain() const { return strain_; }
  void set_strain(double strain) {
    strain_ = strain;
    shift_ = std::fmod(strain * lz_, lx_);
    if (shift_ < 0.0) shift_ += lx_;
  }
  /// LE displacement of the upper image along x, in [0, Lx).
  [[nodiscard]] double shift() const { return shift_; }

  /// Minimum-image separation r = x_j - x_i (pointing from i to j), across the sheared
  /// boundary. Valid for any positions (wrapped or not).
  [[nodiscard]] Vec3 separation(const Vec3& xi, const Vec3& xj) const {
    double dx = xj.x - xi.x;
    double dy = xj.y - xi.y;
    double dz = xj.z - xi.z;
    const double kz = std::nearbyint(dz / lz_);
    dz -= kz * lz_;
    dx -= kz * shift_;
    dx -= lx_ * std::nearbyint(dx / lx_);
    dy -= ly_ * std::nearbyint(dy / ly_);
    return {dx, dy, dz};
  }

  /// Maps a position into the primary box [0,Lx) x [0,Ly) x [0,Lz); crossing the z boundary
  /// moves x by the LE shift. The non-affine velocity is unchanged by the mapping.
  [[nodiscard]] Vec3 wrap(Vec3 p) const {
    const double kz = std::floor(p.z / lz_);
    p.z -= kz * lz_;
    p.x -= kz * shift_;
    p.x -= lx_ * std::floor(p.x / lx_);
    p.y -= ly_ * std::floor(p.y / ly_);
    // Guard the upper edge against round-off (x - Lx*floor(x/Lx) can return Lx).
    if (p.x >= lx_) p.x -= lx_;
    if (p.y >= ly_) p.y -= ly_;
    if (p.z >= lz_) p.z -= lz_;
    return p;
  }

 private:
  double lx_ = 1.0;
  double ly_ = 1.0;
  double lz_ = 1.0;
  double strain_ = 0.0;
  double shift_ = 0.0;
};

}  // namespace shearrev::sim
