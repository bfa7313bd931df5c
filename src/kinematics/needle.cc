#include "octsuture/kinematics/needle.h"
#include "octsuture/output_file.h"

#include <cmath>
#include <fstream>
#include <numbers>
#include <stdexcept>

namespace octsuture {

bool NeedleGeometry::IsValid(std::string* error) const {
  auto bad = [&](const char* what) {
    if (error) *error = what;
    return false;
  };
  if (!(arc_length_m > 0.0)) return bad("needle.arc_length_m must be positive");
  if (!(width_m > 0.0)) return bad("needle.width_m must be positive");
  if (!(tip_length_m > 0.0 && tip_length_m < arc_length_m))
    return bad("needle.tip_length_m must be positive and shorter than needle.arc_length_m");
  if (!(width_m < radius_m())) return bad("needle.width_m must be smaller than the needle radius");
  return true;
}

double NeedleGeometry::radius_m() const { return set_radius_m > 0.0 ? set_radius_m : arc_length_m / std::numbers::pi; }
double NeedleGeometry::body_length_m() const { return arc_length_m - tip_length_m; }
double NeedleGeometry::body_angle_rad() const { return body_length_m() / radius_m(); }
Eigen::Vector3d NeedleGeometry::p_NC() const { return {0.0, radius_m(), 0.0}; }

Eigen::Vector3d NeedleGeometry::BodyPoint(double s) const {
  const double r = radius_m(), th = s / r;
  return {-r * std::sin(th), r * (1.0 - std::cos(th)), 0.0};
}

Eigen::Vector3d NeedleGeometry::p_NTip() const { return {tip_length_m, 0.0, 0.0}; }
Eigen::Vector3d NeedleGeometry::p_NBody() const { return BodyPoint(0.5 * body_length_m()); }
Eigen::Vector3d NeedleGeometry::p_NTail() const { return BodyPoint(body_length_m()); }

double NeedleSurfaceDistance(const NeedleGeometry& g, const Eigen::Vector3d& p) {
  const double r = g.radius_m(), a = 0.5 * g.width_m, L = g.tip_length_m;
  // body: the angle of p about the circle's centre, measured like θ
  const Eigen::Vector3d q = p - g.p_NC();  // in the plane: (−r sin θ, −r cos θ) at the centreline
  const double th = std::atan2(-q.x(), -q.y());
  double body;
  if (th >= 0.0 && th <= g.body_angle_rad()) {
    body = std::hypot(std::hypot(q.x(), q.y()) - r, q.z()) - a;
  } else if (th > g.body_angle_rad()) {  // beyond the tail: the flat end disc
    const Eigen::Vector3d c = g.BodyPoint(g.body_length_m());
    const double the = g.body_angle_rad();
    const Eigen::Vector3d back(std::cos(the) * -1.0, std::sin(the), 0.0);  // −tangent at the tail
    const Eigen::Vector3d d = p - c;
    const double ax = d.dot(back), rad = (d - ax * back).norm();
    body = ax <= 0.0 ? rad - a : (rad <= a ? ax : std::hypot(ax, rad - a));
  } else {
    body = INFINITY;  // ahead of the origin: the tip cone covers it
  }
  // tip cone: from radius a at the origin to 0 at (L, 0, 0), along x_N
  const double t = p.x(), rho = std::hypot(p.y(), p.z());
  const double len = std::hypot(L, a), cs = L / len, sn = a / len;  // cone half-angle's cos and sin
  double tip;
  if (t < 0.0) {
    tip = INFINITY;  // behind the origin the body decides
  } else {
    // distance to the slanted generator line from (0, a) to (L, 0) in (t, rho)
    const double u = ((t - 0.0) * cs - (rho - a) * sn);  // along the generator, from its base
    const double n = (t * sn + (rho - a) * cs);           // across it, outward positive
    if (u < 0.0) tip = rho <= a ? std::max(n, -t) : std::hypot(t, rho - a);
    else if (u > len) tip = std::hypot(t - L, rho);
    else tip = n;
  }
  return std::min(body, tip);
}

std::vector<NeedleSurfacePoint> SampleNeedleSurface(const NeedleGeometry& g, double spacing) {
  std::string why;
  if (!g.IsValid(&why)) throw std::invalid_argument(why);
  if (!(spacing > 0.0 && spacing < g.width_m)) throw std::invalid_argument("needle cloud spacing must be in (0, width)");
  const double r = g.radius_m(), a = 0.5 * g.width_m;
  const int around = std::max(8, static_cast<int>(std::ceil(2.0 * std::numbers::pi * a / spacing)));
  std::vector<NeedleSurfacePoint> out;

  // body: tube of radius a around c(θ); the ring at θ has normals
  // cos φ · (−y_N rotated) + sin φ · z_N
  const int along = static_cast<int>(std::ceil(g.body_length_m() / spacing));
  for (int i = 0; i <= along; ++i) {
    const double s = g.body_length_m() * i / along;
    const double th = s / r;
    const Eigen::Vector3d c = g.BodyPoint(s);
    const Eigen::Vector3d radial(std::sin(th), std::cos(th), 0.0);  // toward the centre
    for (int k = 0; k < around; ++k) {
      const double phi = 2.0 * std::numbers::pi * k / around;
      const Eigen::Vector3d n = -std::cos(phi) * radial + std::sin(phi) * Eigen::Vector3d::UnitZ();
      out.push_back({c + a * n, n, false});
    }
  }
  // tail end cap (flat disc at the swage), normal along the backward tangent
  const double th_end = g.body_angle_rad();
  const Eigen::Vector3d back(-std::cos(th_end), std::sin(th_end), 0.0);
  const Eigen::Vector3d radial_end(std::sin(th_end), std::cos(th_end), 0.0);
  for (double rho = spacing; rho < a; rho += spacing) {
    const int n_ring = std::max(6, static_cast<int>(std::ceil(2.0 * std::numbers::pi * rho / spacing)));
    for (int k = 0; k < n_ring; ++k) {
      const double phi = 2.0 * std::numbers::pi * k / n_ring;
      const Eigen::Vector3d d = -std::cos(phi) * radial_end + std::sin(phi) * Eigen::Vector3d::UnitZ();
      out.push_back({g.p_NTail() + rho * d, back, false});
    }
  }
  // tip cone: along +x_N from the origin, radius a (1 − u), u = x / tip_length
  const double L = g.tip_length_m;
  const double slope = a / L;  // the cone's normal leans forward by atan(a/L)
  const double nx = slope / std::sqrt(1.0 + slope * slope), nr = 1.0 / std::sqrt(1.0 + slope * slope);
  const int along_tip = static_cast<int>(std::ceil(L / spacing));
  for (int i = 0; i < along_tip; ++i) {
    const double u = static_cast<double>(i) / along_tip;
    const double rho = a * (1.0 - u);
    const int n_ring = std::max(6, static_cast<int>(std::ceil(2.0 * std::numbers::pi * rho / spacing)));
    for (int k = 0; k < n_ring; ++k) {
      const double phi = 2.0 * std::numbers::pi * k / n_ring;
      const Eigen::Vector3d d(0.0, -std::cos(phi), std::sin(phi));
      out.push_back({Eigen::Vector3d(u * L, 0.0, 0.0) + rho * d, (nx * Eigen::Vector3d::UnitX() + nr * d).normalized(), true});
    }
  }
  out.push_back({g.p_NTip(), Eigen::Vector3d::UnitX(), true});
  return out;
}

void WriteNeedlePly(const std::vector<NeedleSurfacePoint>& cloud, const std::string& path) {
  OutputFile file(path);
  std::ostream& f = file.stream();
  f << "ply\nformat ascii 1.0\ncomment octsuture needle model, frame N, millimetres\n"
    << "element vertex " << cloud.size() << "\n"
    << "property float x\nproperty float y\nproperty float z\n"
    << "property float nx\nproperty float ny\nproperty float nz\nproperty uchar tip\nend_header\n";
  for (const auto& p : cloud)
    f << p.p_N.x() * 1e3 << ' ' << p.p_N.y() * 1e3 << ' ' << p.p_N.z() * 1e3 << ' ' << p.n_N.x() << ' ' << p.n_N.y()
      << ' ' << p.n_N.z() << ' ' << (p.tip ? 1 : 0) << '\n';
  file.Commit();
}

std::vector<NeedleCapsule> NeedleCollisionCapsules(const NeedleGeometry& g, int body_segments) {
  if (body_segments < 1) throw std::invalid_argument("NeedleCollisionCapsules: need at least one segment");
  std::vector<NeedleCapsule> out;
  const double a = 0.5 * g.width_m, r = g.radius_m();
  const double dth = g.body_angle_rad() / body_segments;
  const double sagitta = r * (1.0 - std::cos(0.5 * dth));  // chord's largest distance from the arc
  for (int i = 0; i < body_segments; ++i)
    out.push_back({g.BodyPoint(i * dth * r), g.BodyPoint((i + 1) * dth * r), a + sagitta});
  out.push_back({Eigen::Vector3d::Zero(), g.p_NTip(), a});
  return out;
}

Pose GraspToX_DN(const NeedleGeometry& g, const Grasp& grasp) {
  const double th = grasp.arc_position_m / g.radius_m();
  // X_ND: D's origin at the grasped centreline point, x_D the forward tangent
  // (cos θ, −sin θ, 0), y_D toward the centre (sin θ, cos θ, 0), z_D = z_N
  Pose X_ND = Pose::Identity();
  X_ND.linear() = Eigen::AngleAxisd(-th, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  X_ND.translation() = g.BodyPoint(grasp.arc_position_m);
  // grasp error: the needle rotated about D's origin, first twist then tilt
  Pose grasp_error = Pose::Identity();
  grasp_error.linear() = (Eigen::AngleAxisd(grasp.tilt_rad, Eigen::Vector3d::UnitY()) *
                    Eigen::AngleAxisd(grasp.twist_rad, Eigen::Vector3d::UnitX()))
                       .toRotationMatrix();
  return grasp_error * X_ND.inverse();
}

double GraspArcPosition(const NeedleGeometry& g, const Pose& X_ED, const Pose& X_EN) {
  const Eigen::Vector3d q = X_EN.inverse() * X_ED.translation() - g.p_NC();
  return std::atan2(-q.x(), -q.y()) * g.radius_m();  // θ of BodyPoint, times r
}

Pose RegraspedX_EN(const NeedleGeometry& g, const Pose& X_EN, double arc_m) {
  Pose D = Pose::Identity();  // N after the turn, in N before it
  D.linear() = Eigen::AngleAxisd(arc_m / g.radius_m(), Eigen::Vector3d::UnitZ()).toRotationMatrix();
  D.translation() = g.p_NC() - D.linear() * g.p_NC();
  return X_EN * D;
}

}  // namespace octsuture
