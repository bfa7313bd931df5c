#include "sim/needle_tissue.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <numbers>

#include <Eigen/LU>

namespace octsuture::sim {
namespace {

// an orthonormal pair normal to t
void Normals(const Eigen::Vector3d& t, Eigen::Vector3d* n1, Eigen::Vector3d* n2) {
  const Eigen::Vector3d a = std::abs(t.x()) < 0.9 ? Eigen::Vector3d::UnitX() : Eigen::Vector3d::UnitY();
  *n1 = t.cross(a).normalized();
  *n2 = t.cross(*n1);
}

// a grid point's hex corners and their shape functions (made once for
// every field interpolated there)
struct Corners {
  std::array<int, 8> nodes;
  std::array<double, 8> N;
  Corners(const HexGrid& grid, const GridPoint& gp) : nodes(grid.HexNodes(gp.hex)), N(HexShape(gp.xi)) {}
};

// rows 3n..3n+2 of M interpolated at a grid point: Σ_c N_c M[3 node_c + 0..2, :]
template <class Matrix>
Eigen::Matrix<double, 3, Matrix::ColsAtCompileTime> InterpolateAt(const Corners& at, const Matrix& M) {
  Eigen::Matrix<double, 3, Matrix::ColsAtCompileTime> out =
      Eigen::Matrix<double, 3, Matrix::ColsAtCompileTime>::Zero(3, M.cols());
  for (int c = 0; c < 8; ++c) out += at.N[c] * M.template middleRows<3>(3 * at.nodes[c]);
  return out;
}

double DistanceToNearest(const std::vector<Eigen::Vector3d>& points, const Eigen::Vector3d& c) {
  double d = INFINITY;
  for (const auto& x : points) d = std::min(d, (x - c).norm());
  return d;
}

}  // namespace

NeedleTissue::NeedleTissue(Tissue* tissue, const NeedleGeometry& needle, const NeedleTissueParams& params)
    : tissue_(tissue), needle_(needle), params_(params) {
  // the finest lateral step of the mesh (its top surface's resolution)
  mesh_step_m_ = INFINITY;
  for (const auto* nodes : {&tissue->grid().x_nodes, &tissue->grid().z_nodes})
    for (size_t i = 1; i < nodes->size(); ++i) mesh_step_m_ = std::min(mesh_step_m_, (*nodes)[i] - (*nodes)[i - 1]);
  if (!std::isfinite(mesh_step_m_)) mesh_step_m_ = 0.0;
}

Eigen::Vector3d NeedleTissue::Centreline_T(double sigma) const {
  const double L = needle_.tip_length_m;
  Eigen::Vector3d c_N;
  if (sigma <= L) c_N = Eigen::Vector3d(L - sigma, 0.0, 0.0);
  else c_N = needle_.BodyPoint(std::min(sigma - L, needle_.body_length_m()));
  return X_TN_ * c_N;
}

Eigen::Vector3d NeedleTissue::Tangent_T(double sigma) const {
  const double L = needle_.tip_length_m;
  Eigen::Vector3d t_N = Eigen::Vector3d::UnitX();
  if (sigma > L) {
    const double th = std::min(sigma - L, needle_.body_length_m()) / needle_.radius_m();
    t_N = Eigen::Vector3d(std::cos(th), -std::sin(th), 0.0);
  }
  return X_TN_.linear() * t_N;
}

bool NeedleTissue::InsideRest(const Eigen::Vector3d& X) const {
  const Eigen::Vector3d& s = tissue_->size_T();
  return std::abs(X.x()) <= 0.5 * s.x() && std::abs(X.z()) <= 0.5 * s.z() && X.y() >= -s.y() &&
         X.y() <= tissue_->wound().TopHeight(X.x(), X.z());
}

Eigen::Vector3d NeedleTissue::DisplacementAt(const Eigen::Vector3d& X) const {
  if (!params_.deformable) return Eigen::Vector3d::Zero();
  // evaluate on the block: outside it, at the nearest mesh point in X's column
  const Corners at(tissue_->grid(), LocatePoint(tissue_->grid(), X, true));
  if (track_.empty() || withdrawn_) return InterpolateAt(at, tissue_->displacement());
  Eigen::Vector3d u = Eigen::Vector3d::Zero();
  for (const Point& p : track_)
    if (p.G.size()) u += InterpolateAt(at, p.G) * p.f;  // (a point just made holds no force yet)
  return u;
}

Eigen::Vector3d NeedleTissue::RestPointAt(const Eigen::Vector3d& p) const {
  if (!params_.deformable) return p;
  // Newton on X + u(X) = p (near a load |∇u| exceeds 1, where the plain
  // fixed-point iteration X = p − u(X) does not converge), from two starts:
  // p − u(p), and the rest point of the nearest point the needle holds
  // shifted by its offset (right where the field is steepest, at the tip)
  const double h = 1e-6;
  auto newton = [&](Eigen::Vector3d X, double* residual) {
    for (int it = 0; it < 20; ++it) {
      const Eigen::Vector3d u = DisplacementAt(X);
      const Eigen::Vector3d r = X + u - p;
      *residual = r.norm();
      if (*residual < 1e-9) break;
      Eigen::Matrix3d J = Eigen::Matrix3d::Identity();
      for (int a = 0; a < 3; ++a) J.col(a) += (DisplacementAt(X + h * Eigen::Vector3d::Unit(a)) - u) / h;
      Eigen::Vector3d step = J.partialPivLu().solve(r);
      if (!step.allFinite()) step = r;
      // at most 0.5 mm a step: the field is only piecewise smooth
      const double n = step.norm();
      if (n > 0.5e-3) step *= 0.5e-3 / n;
      X -= step;
    }
    *residual = (X + DisplacementAt(X) - p).norm();
    return X;
  };
  double r1 = 0.0;
  Eigen::Vector3d X = newton(p - DisplacementAt(p), &r1);
  if (r1 < 1e-7 || track_.empty() || withdrawn_) return X;
  const Point* nearest = &track_.front();
  for (const Point& q : track_)
    if ((q.x_T - p).squaredNorm() < (nearest->x_T - p).squaredNorm()) nearest = &q;
  double r2 = 0.0;
  const Eigen::Vector3d X2 = newton(nearest->X_T + (p - nearest->x_T), &r2);
  return r2 < r1 ? X2 : X;
}

Eigen::Vector3d NeedleTissue::SurfaceNormal_T(const Eigen::Vector3d& X) const {
  const double h = 1e-6;
  const WoundShape& w = tissue_->wound();
  const double dx = (w.TopHeight(X.x() + h, X.z()) - w.TopHeight(X.x() - h, X.z())) / (2 * h);
  const double dz = (w.TopHeight(X.x(), X.z() + h) - w.TopHeight(X.x(), X.z() - h)) / (2 * h);
  return Eigen::Vector3d(-dx, 1.0, -dz).normalized();
}

bool NeedleTissue::OnBlockSide(const Eigen::Vector3d& X) const {
  const Eigen::Vector3d& size = tissue_->size_T();
  return std::abs(X.x()) >= 0.5 * size.x() - 1e-9 || std::abs(X.z()) >= 0.5 * size.z() - 1e-9 || X.y() <= -size.y() + 1e-9;
}

Eigen::Vector3d NeedleTissue::SurfacePointOver(const Eigen::Vector3d& X) const {
  // along the normal of the surface point straight over X, out past the surface
  const WoundShape& w = tissue_->wound();
  const Eigen::Vector3d top(X.x(), w.TopHeight(X.x(), X.z()), X.z());
  const Eigen::Vector3d n = SurfaceNormal_T(top);
  double reach = std::max(0.0, (top - X).dot(n)) + 1e-4;
  for (int i = 0; i < 8 && InsideRest(X + reach * n); ++i) reach *= 2.0;
  return InsideRest(X) ? BoundaryBetween(X, X + reach * n) : X;
}

Eigen::Vector3d NeedleTissue::BoundaryBetween(const Eigen::Vector3d& in, const Eigen::Vector3d& out) const {
  Eigen::Vector3d a = in, b = out;
  for (int it = 0; it < 60; ++it) {
    const Eigen::Vector3d m = 0.5 * (a + b);
    (InsideRest(m) ? a : b) = m;
  }
  return 0.5 * (a + b);
}

double NeedleTissue::ProjectOntoNeedle(const Eigen::Vector3d& x, double sigma) const {
  // Newton on |c(σ) − x|² with dc/dσ = −t
  for (int it = 0; it < 4; ++it) sigma = std::max(0.0, sigma + (Centreline_T(sigma) - x).dot(Tangent_T(sigma)));
  return sigma;
}

bool NeedleTissue::AddPoint(const Eigen::Vector3d& X, double sigma, bool suture) {
  Point p;
  p.X_T = X;
  p.x_T = X;  // until the next solve
  p.sigma = sigma;
  if (params_.deformable) {
    // the mesh's faceted surface lies within a chord of the true one (more on
    // steep walls): step inward along the surface normal until the point is on the mesh
    Eigen::Vector3d Xc = X;
    Xc.y() = std::min(Xc.y(), tissue_->wound().TopHeight(Xc.x(), Xc.z()) - 1e-10);
    const Eigen::Vector3d inward = -SurfaceNormal_T(Xc);
    for (int i = 0; i < 80 && (p.gp = LocatePoint(tissue_->grid(), Xc)).hex < 0; ++i) Xc += 10e-6 * inward;
    if (p.gp.hex < 0) return false;  // outside the block: nothing to hold
    if (!defer_responses_) {
      const ElasticSolver& solver = tissue_->Solver();
      std::vector<ElasticSolver::Row> rows;
      for (int a = 0; a < 3; ++a) rows.push_back(solver.PointRow(p.gp, Eigen::Vector3d::Unit(a), 0.0));
      p.G = solver.UnitResponses(rows);
    }
  }
  if (suture) suture_rest_.push_back(X);
  track_.push_back(std::move(p));
  return true;
}

void NeedleTissue::FlushResponses() {
  defer_responses_ = false;
  if (!params_.deformable) return;
  std::vector<size_t> waiting;
  for (size_t k = 0; k < track_.size(); ++k)
    if (track_[k].G.size() == 0) waiting.push_back(k);
  if (waiting.empty()) return;
  const ElasticSolver& solver = tissue_->Solver();
  std::vector<ElasticSolver::Row> rows;
  for (size_t k : waiting)
    for (int a = 0; a < 3; ++a) rows.push_back(solver.PointRow(track_[k].gp, Eigen::Vector3d::Unit(a), 0.0));
  const Eigen::MatrixXd G = solver.UnitResponses(rows);
  for (size_t i = 0; i < waiting.size(); ++i) track_[waiting[i]].G = G.middleCols(3 * static_cast<Eigen::Index>(i), 3);
}

bool NeedleTissue::StartContact(const Eigen::Vector3d& Xc) {
  defer_responses_ = true;
  const bool started = StartContactPoints(Xc);
  FlushResponses();
  return started;
}

bool NeedleTissue::StartContactPoints(const Eigen::Vector3d& Xc) {
  if (!AddPoint(Xc, 0.0)) return false;
  track_.back().contact = true;
  // six more points on a ring of the needle's radius, on the surface around Xc
  const Eigen::Vector3d n = SurfaceNormal_T(Xc);
  Eigen::Vector3d e1, e2;
  Normals(n, &e1, &e2);
  const double a = 0.5 * needle_.width_m;
  for (int i = 0; i < 6; ++i) {
    const double th = i * std::numbers::pi / 3.0;
    Eigen::Vector3d X = Xc + a * (std::cos(th) * e1 + std::sin(th) * e2);
    X.y() = tissue_->wound().TopHeight(X.x(), X.z()) - 1e-9;
    if (!InsideRest(X) || !AddPoint(X, 0.0, false)) continue;
    track_.back().contact = true;
    track_.back().offset_T = X - Xc;
  }
  contact_rest_ = Xc;
  return true;
}

void NeedleTissue::DropContact(bool keep_centre) {
  std::vector<Point> kept;
  for (auto& p : track_) {
    if (!p.contact) {
      kept.push_back(std::move(p));
    } else if (keep_centre && p.offset_T.isZero()) {
      p.contact = false;
      kept.push_back(std::move(p));
    }
  }
  track_ = std::move(kept);
}

void NeedleTissue::SolveForces() {
  const int m = static_cast<int>(track_.size());
  if (m == 0 || !params_.deformable) return;
  const double f_max = params_.friction_n_per_m * params_.track_spacing_m;
  // warm start: each point slips as it did at the last update; a point
  // that sticks but would need more than friction starts to slip
  std::vector<double> slip_sign(m, 0.0);  // 0: stick
  for (int k = 0; k < m; ++k) slip_sign[k] = track_[k].slipping ? track_[k].slip_sign : 0.0;
  const Eigen::Vector3d tip = Centreline_T(0.0);
  // flexibility blocks S_kj
  std::vector<Eigen::Matrix3d> S(static_cast<size_t>(m) * m);
  for (int k = 0; k < m; ++k) {
    const Corners at(tissue_->grid(), track_[k].gp);
    for (int j = 0; j < m; ++j) S[k * m + j] = InterpolateAt(at, track_[j].G);
  }
  auto position = [&](int k, const auto& force_of) {
    Eigen::Vector3d x = track_[k].X_T;
    for (int j = 0; j < m; ++j) x += S[k * m + j] * force_of(j);
    return x;
  };
  // body points: which centreline point each lies against, at the new pose
  for (int k = 0; k < m; ++k) {
    Point& p = track_[k];
    if (p.body) p.sigma = ProjectOntoNeedle(position(k, [&](int j) { return track_[j].f; }), p.sigma);
  }
  std::vector<char> pressed(m, 0);
  for (int k = 0; k < m; ++k) pressed[k] = track_[k].pressed;
  Eigen::VectorXd f(3 * m);
  // The body points' contact is a linear complementarity problem (pressed:
  // at the centreline's level, pushing; free: no force, not inside the
  // needle) whose matrix, the flexibility's normal part with the track's
  // equations eliminated, is symmetric and positive semi-definite. Flipping
  // every violated point at once can cycle (close points whose loads nearly
  // depend on each other press and release each other in turn); flipping
  // the first violated one alone (Murty's least-index rule) ends, on a
  // definite matrix, at the one solution. Slips start as the friction needs
  // them, once each.
  // Body points closer than the mesh resolves (more of them along the
  // needle than element nodes under it) make that matrix singular: each
  // pressed point is given a contact compliance of kBodyCompliance of the
  // largest point flexibility, which makes it definite (the surface then
  // sits below the centreline by that compliance times the point's force:
  // nanometres) and the solution unique.
  constexpr double kBodyCompliance = 1e-6;
  double compliance = 0.0;
  for (int k = 0; k < m; ++k) compliance = std::max(compliance, S[k * m + k].diagonal().maxCoeff());
  compliance *= kBodyCompliance;
  const int max_passes = 8 + 4 * m;
  for (int pass = 0; pass < max_passes; ++pass) {
    Eigen::MatrixXd A = Eigen::MatrixXd::Zero(3 * m, 3 * m);
    Eigen::VectorXd b = Eigen::VectorXd::Zero(3 * m);
    for (int k = 0; k < m; ++k) {
      const Point& p = track_[k];
      if (p.body) {
        // pressed: at the centreline's level along n, no force across n; else free
        Eigen::Vector3d e1, e2;
        Normals(p.n_T, &e1, &e2);
        if (!pressed[k]) {
          A.block<3, 3>(3 * k, 3 * k).setIdentity();
          continue;
        }
        for (int j = 0; j < m; ++j) A.block<1, 3>(3 * k, 3 * j) = p.n_T.transpose() * S[k * m + j];
        A.block<1, 3>(3 * k, 3 * k) += compliance * p.n_T.transpose();
        b[3 * k] = p.n_T.dot(Centreline_T(p.sigma) - p.X_T);
        A.block<1, 3>(3 * k + 1, 3 * k) = e1.transpose();
        A.block<1, 3>(3 * k + 2, 3 * k) = e2.transpose();
        continue;
      }
      Eigen::Matrix3d R;  // rows: the directions the point's three equations act along
      Eigen::Vector3d target;
      if (p.contact) {  // the patch moves with the tip
        R = Eigen::Matrix3d::Identity();
        target = tip + p.offset_T;
      } else {
        const Eigen::Vector3d t = Tangent_T(p.sigma);
        Eigen::Vector3d n1, n2;
        Normals(t, &n1, &n2);
        R.row(0) = n1.transpose();
        R.row(1) = n2.transpose();
        R.row(2) = t.transpose();
        target = Centreline_T(p.sigma);
      }
      for (int a = 0; a < 3; ++a) {
        const int row = 3 * k + a;
        if (a == 2 && slip_sign[k] != 0.0) {
          // slipping: the friction force along the needle is f_max
          A.block<1, 3>(row, 3 * k) = R.row(2);
          b[row] = slip_sign[k] * f_max;
          continue;
        }
        for (int j = 0; j < m; ++j) A.block<1, 3>(row, 3 * j) = R.row(a) * S[k * m + j];
        b[row] = R.row(a).dot(target - p.X_T);
      }
    }
    f = A.partialPivLu().solve(b);
    bool changed = false, flipped = false;
    for (int k = 0; k < m; ++k) {
      const Point& p = track_[k];
      if (p.contact) continue;
      if (p.body) {
        // one-sided: a pressed point that would pull lets go; a free one the
        // needle has come into is pressed (the first such point only)
        if (flipped) continue;
        if (pressed[k] && p.n_T.dot(f.segment<3>(3 * k)) > 0.0) {
          pressed[k] = 0;
          changed = flipped = true;
        } else if (!pressed[k] &&
                   p.n_T.dot(position(k, [&](int j) { return f.segment<3>(3 * j); }) - Centreline_T(p.sigma)) > 0.0) {
          pressed[k] = 1;
          changed = flipped = true;
        }
        continue;
      }
      const double ft = Tangent_T(p.sigma).dot(f.segment<3>(3 * k));
      if (slip_sign[k] == 0.0 && std::abs(ft) > f_max) {
        slip_sign[k] = ft > 0.0 ? 1.0 : -1.0;
        changed = true;
      }
    }
    if (!changed) break;
    if (pass + 1 == max_passes) ++unconverged_solves_;
  }
  for (int k = 0; k < m; ++k) {
    track_[k].f = f.segment<3>(3 * k);
    track_[k].slipping = slip_sign[k] != 0.0;
    track_[k].slip_sign = slip_sign[k];
    track_[k].pressed = pressed[k];
  }
  for (int k = 0; k < m; ++k) track_[k].x_T = position(k, [&](int j) { return track_[j].f; });
  // slipping points: where along the needle they now are
  for (int k = 0; k < m; ++k) {
    Point& p = track_[k];
    if (slip_sign[k] != 0.0 && !p.body) p.sigma = ProjectOntoNeedle(p.x_T, p.sigma);
  }
}

bool NeedleTissue::AddBodyContacts() {
  const double spacing = params_.track_spacing_m;
  const double near = spacing + needle_.width_m;
  // body points the needle has left behind (off its ends, or clear of it) go
  {
    std::vector<Point> kept;
    for (auto& p : track_) {
      if (p.body && !p.pressed &&
          (p.sigma < spacing || p.sigma > needle_.arc_length_m || -p.n_T.dot(p.x_T - Centreline_T(p.sigma)) > near))
        continue;
      kept.push_back(std::move(p));
    }
    track_ = std::move(kept);
  }
  // new ones, half a track spacing apart along the body (sparser ones
  // leave the surface between them bulging above the centreline), or 0.6
  // of the mesh's step where that is coarser (loads closer than about half
  // an element are nearly dependent, and the solve goes wild); clear of the
  // track and the indenting patch by a track spacing and the needle's
  // radius (the tissue nearer is held on the needle already)
  const double apart = std::max(0.5 * spacing, 0.6 * mesh_step_m_);
  const double near_seed = spacing + 0.5 * needle_.width_m;
  std::vector<Eigen::Vector3d> holding, bodies;
  for (const Point& p : track_) (p.body ? bodies : holding).push_back(p.x_T);
  holding.push_back(Centreline_T(0.0));
  bool added = false;
  const WoundShape& w = tissue_->wound();
  defer_responses_ = true;  // the new points' responses in one solve, below
  for (double sigma = 2.0 * spacing; sigma <= needle_.arc_length_m; sigma += 0.25 * spacing) {
    const Eigen::Vector3d c = Centreline_T(sigma);
    if (c.y() > w.TopHeight(c.x(), c.z()) + 1e-3) continue;  // well above the tissue
    if (DistanceToNearest(holding, c) < near_seed || DistanceToNearest(bodies, c) < apart) continue;
    const Eigen::Vector3d X = RestPointAt(c);
    if (!InsideRest(X)) continue;
    // the surface point over it, along the surface's normal
    const Eigen::Vector3d Xs = SurfacePointOver(X);
    if (!AddPoint(Xs, sigma, false)) continue;
    Point& p = track_.back();
    p.body = true;
    p.pressed = true;
    p.n_T = SurfaceNormal_T(Xs);
    bodies.push_back(c);
    added = true;
  }
  FlushResponses();
  return added;
}

bool NeedleTissue::NearOwnHole(const Eigen::Vector3d& Xs, bool entry) const {
  // A needle cannot come out through the hole it went in by, nor go back in
  // through the one it came out of, while it moves on: the material within
  // the needle's width of the newest crossing (at rest) is that hole's rim.
  // Near a held point the finite-element field is too coarse to say on
  // which side of the rim the tip is, and the rest-mapped tip can flicker
  // across it; such a flicker is not a crossing.
  // The opposite wall of a narrow wound can lie that close too (the needle
  // fills the gap there): a surface facing away from the hole's (normals
  // more than 60° apart) is not its rim.
  if (!params_.deformable || crossings_.empty() || crossings_.back().entry != entry) return false;
  const Eigen::Vector3d& X = crossings_.back().X_T;
  return (Xs - X).norm() < needle_.width_m && SurfaceNormal_T(Xs).dot(SurfaceNormal_T(X)) > 0.5;
}

void NeedleTissue::Update(const Pose& X_TN, double t) {
  X_TN_ = X_TN;
  t_ = t;
  const double length = needle_.arc_length_m;
  if (withdrawn_) return;
  if (params_.deformable) {
    // the needle's tail has passed points beyond its length: they are free
    std::vector<Point> kept;
    for (auto& p : track_)
      if (p.sigma <= length || p.contact) kept.push_back(std::move(p));
    track_ = std::move(kept);
    SolveForces();
    if (params_.body_contact && AddBodyContacts()) SolveForces();
  } else {
    // rigid: points stay where they were made; σ follows the needle's advance
    for (Point& p : track_) p.sigma = ProjectOntoNeedle(p.X_T, p.sigma);
  }
  const Eigen::Vector3d tip = Centreline_T(0.0);
  force_T_.setZero();
  for (const Point& p : track_) force_T_ -= p.f;
  // The tip crosses the surface where it passes through the deformed
  // surface: the boundary point between its previous and present rest
  // points, deformed, lies at the tip. Where the tissue about the tip is
  // folded (points the needle holds pull it steeply), X + u(X) = tip has
  // solutions on both sides of the surface and the rest-mapped tip can jump
  // from one to the other; the boundary between such a pair lies far from
  // the tip once deformed (0.55 mm, in a porcine-skin stitch whose real
  // crossings came within 6 µm of the tip). That is a jump of the map, not
  // a crossing: the tip keeps its side.
  // A jump is transient (the rest-mapped tip is back on its side within
  // milliseconds: 12 ms in that stitch); a crossing persists. Where the
  // tissue is compressed hard (a narrow wound's wall pressed by the
  // needle), the rest-mapped tip moves 0.13 mm in an update and the
  // boundary lies 0.1 mm from the tip although the crossing is real: a
  // change of side that persists for kSideChangeUpdates updates is a
  // crossing, at the boundary point where it began.
  constexpr double kCrossingAtTip_m = 50e-6;
  constexpr int kSideChangeUpdates = 10;
  // true: the change of side at boundary point *Xs counts (*Xs may be moved
  // back to where a persisting change began)
  auto crossing_counts = [&](Eigen::Vector3d* Xs) {
    // the block's sides and bottom lie millimetres from any needle: a change
    // of side through them is the map jumping out of the block, never a crossing
    if (OnBlockSide(*Xs)) {
      side_change_updates_ = 0;
      return false;
    }
    if (!params_.deformable || (*Xs + DisplacementAt(*Xs) - tip).norm() <= kCrossingAtTip_m) {
      side_change_updates_ = 0;
      return true;
    }
    if (side_change_updates_ == 0) side_change_rest_ = *Xs;
    if (++side_change_updates_ < kSideChangeUpdates) return false;
    *Xs = side_change_rest_;
    side_change_updates_ = 0;
    return true;
  };

  switch (state_) {
    case Tip::kOutside: {
      const Eigen::Vector3d X = RestPointAt(tip);
      const bool inside = InsideRest(X);
      if (!inside) side_change_updates_ = 0;  // back on its side: it was a jump
      if (inside) {
        // where it went in: on the rest surface between its last point
        // outside and this one (with no such point, over it along the normal)
        Eigen::Vector3d Xs = have_prev_ && !InsideRest(prev_tip_rest_) ? BoundaryBetween(X, prev_tip_rest_) : SurfacePointOver(X);
        if (have_prev_ && !crossing_counts(&Xs)) break;  // the map jumped (prev_tip_rest_ stays the last point outside)
        if (NearOwnHole(Xs, false)) {
          // the rim of the hole the tip has just come out of: the tip is in
          // the hole's neighbourhood, not at new tissue; prev_tip_rest_ stays
          // the last point outside
          break;
        }
        if (!params_.deformable || params_.puncture_force_n <= 0.0) {
          crossings_.push_back({true, Xs, Xs + DisplacementAt(Xs), t});
          state_ = Tip::kInside;
          AddPoint(Xs, 0.0);
          last_point_rest_ = Xs;
        } else if (StartContact(Xs)) {
          state_ = Tip::kIndenting;
          SolveForces();
        }
      }
      // the last point outside (or, once in or indenting, the tip's rest point)
      if (!inside || state_ != Tip::kOutside) prev_tip_rest_ = X;
      break;
    }
    case Tip::kIndenting: {
      Eigen::Vector3d f = Eigen::Vector3d::Zero();  // on the tissue, over the patch
      for (const Point& p : track_)
        if (p.contact) f += p.f;
      // pulling back: released if the tip is out of the tissue; if it is still
      // in (sliding along a wall it grazes), it has cut in
      const bool pulling = f.dot(SurfaceNormal_T(contact_rest_)) > 0.0;
      const Eigen::Vector3d X_tip_held = RestPointAt(tip);
      if (pulling && !InsideRest(X_tip_held)) {
        DropContact(false);
        suture_rest_.pop_back();
        state_ = Tip::kOutside;
        SolveForces();  // the field without the patch
        // let go, the tissue springs back and may close over the tip (a tip
        // that dragged the floor up a wall): the last point outside is then
        // the one under the patch's field, so that the next contact is made
        // on the surface between the two, not inside the tissue
        const Eigen::Vector3d X_tip_free = RestPointAt(tip);
        prev_tip_rest_ = InsideRest(X_tip_free) ? X_tip_held : X_tip_free;
      } else if (pulling || f.norm() >= params_.puncture_force_n) {
        crossings_.push_back({true, contact_rest_, tip, t});
        DropContact(true);  // the patch's centre becomes the track's first point
        state_ = Tip::kInside;
        SolveForces();  // the field with the centre held on the needle, the ring let go
        // the tissue springs back along the needle (the puncture point slides
        // up it): lay the track at once along the needle from there to the
        // tip, over the material now lying on it; a tip that dragged the
        // dimple across a wall is already out on the far side
        auto entry_sigma = [&] {
          double sigma = 0.0;
          for (const Point& p : track_)
            if (!p.body && (p.X_T - contact_rest_).norm() < 1e-12) sigma = p.sigma;
          return sigma;
        };
        double sigma_entry = entry_sigma();
        // the body's surface contacts on the stretch the needle has now cut
        // into are inside the tissue: they let go, and the puncture point
        // slides on up
        {
          const size_t before = track_.size();
          std::erase_if(track_, [&](const Point& p) { return p.body && p.sigma <= sigma_entry; });
          if (track_.size() != before) {
            SolveForces();
            sigma_entry = entry_sigma();
          }
        }
        Eigen::Vector3d last_inside = contact_rest_;
        bool out = false;
        Eigen::Vector3d X_out = Eigen::Vector3d::Zero();
        defer_responses_ = true;  // the new track points' responses in one solve
        for (double sigma = sigma_entry - params_.track_spacing_m; sigma > 0.0 && !out;
             sigma -= params_.track_spacing_m) {
          const Eigen::Vector3d X = RestPointAt(Centreline_T(sigma));
          if (!InsideRest(X)) {
            out = true;
            X_out = X;
          } else if (AddPoint(X, sigma)) {
            last_inside = X;
          }
        }
        FlushResponses();
        const Eigen::Vector3d X_tip = RestPointAt(tip);
        if (!out && !InsideRest(X_tip)) {
          out = true;
          X_out = X_tip;
        }
        bool exited = false;
        if (out) {
          const Eigen::Vector3d Xs = BoundaryBetween(last_inside, X_out);
          if (!NearOwnHole(Xs, true) && !OnBlockSide(Xs)) {
            crossings_.push_back({false, Xs, Xs + DisplacementAt(Xs), t});
            suture_rest_.push_back(Xs);  // the suture leaves by the exit's hole
            state_ = Tip::kOutside;
            exited = true;
          }
        }
        last_point_rest_ = last_inside;
        prev_tip_rest_ = exited || InsideRest(X_tip) ? X_tip : last_inside;
        SolveForces();
      }
      break;
    }
    case Tip::kInside: {
      const Eigen::Vector3d X = RestPointAt(tip);
      const bool inside = InsideRest(X);
      if (inside) side_change_updates_ = 0;  // back on its side: it was a jump
      if (!inside) {
        Eigen::Vector3d Xs = BoundaryBetween(prev_tip_rest_, X);
        if (NearOwnHole(Xs, true)) break;  // still at the rim of its bite (prev_tip_rest_ stays inside)
        if (!crossing_counts(&Xs)) break;  // the map jumped (prev_tip_rest_ stays the last point inside)
        crossings_.push_back({false, Xs, Xs + DisplacementAt(Xs), t});
        suture_rest_.push_back(Xs);  // the suture leaves by the exit's hole
        state_ = Tip::kOutside;
      } else if ((X - last_point_rest_).norm() >= params_.track_spacing_m) {
        AddPoint(X, 0.0);
        last_point_rest_ = X;
      }
      prev_tip_rest_ = X;
      break;
    }
  }
  have_prev_ = true;
}

void NeedleTissue::SyncTissue() {
  if (!params_.deformable || withdrawn_) return;
  Eigen::VectorXd u = Eigen::VectorXd::Zero(3 * tissue_->grid().num_nodes());
  for (const Point& p : track_) u += p.G * p.f;
  tissue_->SetDisplacement(u);
}

void NeedleTissue::WithdrawAndRelax(double residual) {
  SyncTissue();
  tissue_->SetDisplacement(residual * tissue_->displacement());
  for (Point& p : track_) p.f.setZero();
  force_T_.setZero();
  withdrawn_ = true;
  state_ = Tip::kOutside;
}

std::vector<Eigen::Vector3d> NeedleTissue::Suture_T() const {
  std::vector<Eigen::Vector3d> out;
  for (const Eigen::Vector3d& X : suture_rest_) out.push_back(X + DisplacementAt(X));
  return out;
}

double NeedleTissue::UntrackedPenetration(double* sigma_at_worst) const {
  if (withdrawn_) return 0.0;
  std::vector<Eigen::Vector3d> held;  // where the tissue is held on the needle's path
  for (const Eigen::Vector3d& X : suture_rest_) held.push_back(X + DisplacementAt(X));
  for (const Point& p : track_)
    if (p.contact) held.push_back(p.x_T);
  // while indenting, the tip sits on the surface it pushes: that is the puncture model
  if (state_ == Tip::kIndenting) held.push_back(Centreline_T(0.0));
  const double allowed = params_.track_spacing_m + needle_.width_m;
  const WoundShape& w = tissue_->wound();
  double worst = 0.0;
  for (double sigma = 0.0; sigma <= needle_.arc_length_m; sigma += 0.1e-3) {
    const Eigen::Vector3d c = Centreline_T(sigma);
    if (DistanceToNearest(held, c) <= allowed) continue;
    const Eigen::Vector3d X = RestPointAt(c);
    if (!InsideRest(X)) continue;
    const Eigen::Vector3d top(X.x(), w.TopHeight(X.x(), X.z()), X.z());
    const double depth = (top.y() - X.y()) * SurfaceNormal_T(top).y();
    if (depth > worst) {
      worst = depth;
      if (sigma_at_worst) *sigma_at_worst = sigma;
    }
  }
  return worst;
}

double NeedleTissue::MaxTrackDisplacement() const {
  double d = 0.0;
  for (const Point& p : track_) d = std::max(d, DisplacementAt(p.X_T).norm());
  return d;
}

}  // namespace octsuture::sim
