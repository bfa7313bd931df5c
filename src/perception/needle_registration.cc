// Registration of the observed needle cloud to the needle model: ICP (PCL)
// from the calibration's guess with shrinking correspondence distances,
// then the second pass: the tip anchored, point to plane, the points near
// the fitted tip weighted up.
#include <algorithm>
#include <cmath>
#include <functional>
#include <sstream>

#include <pcl/point_cloud.h>
#include <pcl/point_types.h>
#include <pcl/registration/icp.h>
#include <pcl/search/kdtree.h>

#include "octsuture/perception/needle_perception.h"

namespace octsuture {

// PCL works in mm here: squared distances of order 1e-4 stay well inside float
struct NeedleRegistration::Impl {
  pcl::PointCloud<pcl::PointNormal>::Ptr model{new pcl::PointCloud<pcl::PointNormal>};
  pcl::search::KdTree<pcl::PointNormal>::Ptr tree{new pcl::search::KdTree<pcl::PointNormal>};
};

namespace {

Eigen::Matrix4f ToMm(const Pose& X) {
  Eigen::Matrix4f T = Eigen::Matrix4f::Identity();
  T.topLeftCorner<3, 3>() = X.linear().cast<float>();
  T.topRightCorner<3, 1>() = (X.translation() * 1e3).cast<float>();
  return T;
}

Pose FromMm(const Eigen::Matrix4f& T) {
  Eigen::Matrix3d R = T.topLeftCorner<3, 3>().cast<double>();
  // re-orthonormalise the float rotation
  const Eigen::JacobiSVD<Eigen::Matrix3d> svd(R, Eigen::ComputeFullU | Eigen::ComputeFullV);
  R = svd.matrixU() * svd.matrixV().transpose();
  Pose X = Pose::Identity();
  X.linear() = R;
  X.translation() = T.topRightCorner<3, 1>().cast<double>() * 1e-3;
  return X;
}

pcl::PointNormal Pn(const Eigen::Vector3d& p_mm, const Eigen::Vector3d& n = Eigen::Vector3d::Zero()) {
  pcl::PointNormal q;
  q.x = static_cast<float>(p_mm.x()), q.y = static_cast<float>(p_mm.y()), q.z = static_cast<float>(p_mm.z());
  q.normal_x = static_cast<float>(n.x()), q.normal_y = static_cast<float>(n.y()), q.normal_z = static_cast<float>(n.z());
  q.curvature = 0.0f;
  return q;
}

// PCL's ICP, point to point and point to plane (the model's normals), with
// the iteration count readable
struct IcpPoint : pcl::IterativeClosestPoint<pcl::PointNormal, pcl::PointNormal> {
  int iterations() const { return nr_iterations_; }
};
struct IcpPlane : pcl::IterativeClosestPointWithNormals<pcl::PointNormal, pcl::PointNormal> {
  int iterations() const { return nr_iterations_; }
};

// a turn by angle about the needle circle's axis (through its centre, along
// z_N): points on the arc move r·angle along it
Pose TurnAboutCircleAxis(const NeedleGeometry& g, double angle_rad) {
  Pose turn = Pose::Identity();
  turn.linear() = Eigen::AngleAxisd(angle_rad, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  turn.translation() = g.p_NC() - turn.linear() * g.p_NC();
  return turn;
}

}  // namespace

NeedleRegistration::NeedleRegistration(const NeedleGeometry& g, double spacing_m)
    : g_(g), model_(SampleNeedleSurface(g, spacing_m)), impl_(std::make_unique<Impl>()) {
  impl_->model->reserve(model_.size());
  for (const NeedleSurfacePoint& p : model_) impl_->model->push_back(Pn(p.p_N * 1e3, p.n_N));
  impl_->tree->setInputCloud(impl_->model);
}

NeedleRegistration::~NeedleRegistration() = default;

IcpResult NeedleRegistration::Register(const std::vector<Eigen::Vector3d>& cloud_in, const Pose& X_ON_guess,
                                       const IcpOptions& o) const {
  IcpResult r;
  // thinned evenly (every k-th point of a cloud in scan order) to max_points
  std::vector<Eigen::Vector3d> thinned;
  const std::vector<Eigen::Vector3d>* use = &cloud_in;
  if (o.max_points > 0 && static_cast<int>(cloud_in.size()) > o.max_points) {
    const double step = static_cast<double>(cloud_in.size()) / o.max_points;
    for (int i = 0; i < o.max_points; ++i) thinned.push_back(cloud_in[static_cast<size_t>(i * step)]);
    use = &thinned;
  }
  const std::vector<Eigen::Vector3d>& cloud_O = *use;
  r.points = static_cast<int>(cloud_O.size());
  if (r.points < o.min_points) {
    r.message = "ICP: " + std::to_string(r.points) + " observed points, fewer than the " +
                std::to_string(o.min_points) + " a fit needs";
    return r;
  }
  for (const Eigen::Vector3d& p : cloud_O)
    if (!p.allFinite()) {
      r.message = "ICP: the observed cloud holds a non-finite point";
      return r;
    }

  // the guess, moved so that the model's upward-facing points under the
  // observed cloud's footprint share its centroid (the guess may be
  // millimetres off before the first calibration)
  Eigen::Vector3d c_obs = Eigen::Vector3d::Zero();
  Eigen::Vector2d lo(INFINITY, INFINITY), hi(-INFINITY, -INFINITY);
  for (const Eigen::Vector3d& p : cloud_O) {
    c_obs += p;
    lo = lo.cwiseMin(Eigen::Vector2d(p.x(), p.z()));
    hi = hi.cwiseMax(Eigen::Vector2d(p.x(), p.z()));
  }
  c_obs /= static_cast<double>(cloud_O.size());
  Pose X_ON = X_ON_guess;
  for (int pass = 0; pass < 3; ++pass) {
    Eigen::Vector3d c = Eigen::Vector3d::Zero();
    int n = 0;
    for (const NeedleSurfacePoint& m : model_) {
      const Eigen::Vector3d p = X_ON * m.p_N, nO = X_ON.linear() * m.n_N;
      if (nO.y() > -0.2) continue;  // faces away from the beam
      if (p.x() < lo.x() || p.x() > hi.x() || p.z() < lo.y() || p.z() > hi.y()) continue;
      c += p, ++n;
    }
    if (n < 10) break;
    X_ON.translation() += c_obs - c / n;
  }

  pcl::PointCloud<pcl::PointNormal>::Ptr src(new pcl::PointCloud<pcl::PointNormal>);
  src->reserve(cloud_O.size());
  for (const Eigen::Vector3d& p : cloud_O) src->push_back(Pn(p * 1e3));
  // one ICP run (point to point, or point to plane on the model's
  // normals); true when it stopped on a convergence criterion (or, when
  // may_stop_at_limit, also on the iteration limit)
  auto run = [&](const pcl::PointCloud<pcl::PointNormal>::Ptr& source, Eigen::Matrix4f* T_NO, double corr_m,
                 bool plane, int* iterations, bool may_stop_at_limit, int max_iterations) {
    auto go = [&](auto& icp) {
      icp.setInputSource(source);
      icp.setInputTarget(impl_->model);
      icp.setSearchMethodTarget(impl_->tree, true);
      icp.setMaxCorrespondenceDistance(corr_m * 1e3);
      icp.setMaximumIterations(max_iterations);
      // converged: a step under 1 µm and 0.14 mrad (0.6 µm at the radius);
      // a stage on the way to a finer one only needs to come within 10 µm
      icp.setTransformationEpsilon(may_stop_at_limit ? 1e-4 : 1e-6);  // mm²
      icp.setTransformationRotationEpsilon(may_stop_at_limit ? 1.0 - 1e-6 : 1.0 - 1e-8);
      icp.setEuclideanFitnessEpsilon(1e-12);
      pcl::PointCloud<pcl::PointNormal> aligned;
      icp.align(aligned, *T_NO);
      bool conv = icp.hasConverged();
      *T_NO = icp.getFinalTransformation();
      *iterations += icp.iterations();
      if (const auto cc = icp.getConvergeCriteria()) {
        using CC = pcl::registration::DefaultConvergenceCriteria<float>;
        if (cc->getConvergenceState() == CC::CONVERGENCE_CRITERIA_ITERATIONS && !may_stop_at_limit) conv = false;
      }
      return conv;
    };
    if (plane) {
      IcpPlane icp;
      return go(icp);
    }
    IcpPoint icp;
    return go(icp);
  };
  // stages of shrinking correspondence distance, from corr0 to the fine one
  auto stages = [&](const pcl::PointCloud<pcl::PointNormal>::Ptr& source, Eigen::Matrix4f* T_NO, double corr0,
                    bool plane, int* iterations) {
    for (double corr = corr0;; corr = std::max(o.fine_correspondence_m, corr / 3.0)) {
      const bool last = corr <= o.fine_correspondence_m;
      if (!run(source, T_NO, corr, plane, iterations, !last, o.max_iterations)) return false;
      if (last) return true;
    }
  };

  // residuals under a fit: distances to the model's surface (analytic)
  const Eigen::Vector3d tip = g_.p_NTip();
  auto score = [&](const Pose& X_ON_fit, IcpResult* out) {
    const Pose X_NO = X_ON_fit.inverse();
    double sum = 0.0, tip_sum = 0.0;
    int in = 0, ntip = 0;
    for (const Eigen::Vector3d& p : cloud_O) {
      const Eigen::Vector3d q = X_NO * p;
      const double d = NeedleSurfaceDistance(g_, q);
      if (std::abs(d) < o.inlier_distance_m) sum += d * d, ++in;
      if ((q - tip).norm() < o.tip_region_m) tip_sum += d * d, ++ntip;
    }
    out->inlier_fraction = static_cast<double>(in) / static_cast<double>(cloud_O.size());
    out->inlier_rms_m = in ? std::sqrt(sum / in) : INFINITY;
    out->tip_points = ntip;
    out->tip_residual_m = ntip ? std::sqrt(tip_sum / ntip) : INFINITY;
  };

  // the first pass: standard ICP, point to point
  Eigen::Matrix4f T = ToMm(X_ON.inverse());
  bool conv = stages(src, &T, o.coarse_correspondence_m, false, &r.iterations_plain);
  r.X_ON_plain = FromMm(T).inverse();
  r.X_ON = r.X_ON_plain;
  r.converged = conv;
  score(r.X_ON_plain, &r);
  if (!conv && o.tip_weight <= 1.0) {  // (with a second pass, that pass's convergence decides)
    r.message = "ICP did not converge in " + std::to_string(o.max_iterations) + " iterations of a stage";
    return r;
  }
  if (o.tip_weight > 1.0) {
    // The second pass.  An arc is self-similar: ICP from observed to model
    // cannot tell a model slid along its own circle, since the model's
    // unseen parts cost nothing, and the first pass often ends slid by
    // tenths of a millimetre or more.  So the observed cloud's tip-most
    // points are first brought to the model's apex (a turn about the
    // circle's axis); then point-to-plane ICP, in which the taper's slope
    // fixes the slide, with the points near the tip counted tip_weight
    // times (PCL's estimate weighs every source point equally, so a point
    // repeated k times carries weight k).
    const double rad = g_.radius_m();
    const Eigen::Vector3d centre = g_.p_NC();
    // progress along the needle toward the apex (m): L at the apex, 0 at
    // N's origin, −r θ on the body
    auto progress = [&](const Eigen::Vector3d& q) {
      if (q.x() > 0.0) return q.x();
      const Eigen::Vector3d c = q - centre;
      return -rad * std::atan2(-c.x(), -c.y());
    };
    auto tip_most = [&](const Pose& X_NO) {
      std::vector<double> u;
      u.reserve(cloud_O.size());
      for (const Eigen::Vector3d& p : cloud_O) u.push_back(progress(X_NO * p));
      // the mean of the farthest few (single stray points do not decide)
      const size_t k = std::min<size_t>(u.size(), 5);
      std::partial_sort(u.begin(), u.begin() + static_cast<long>(k), u.end(), std::greater<double>());
      double m = 0.0;
      for (size_t i = 0; i < k; ++i) m += u[i];
      return m / static_cast<double>(k);
    };
    Pose X_NO = r.X_ON_plain.inverse();
    const double gap = g_.tip_length_m - tip_most(X_NO);
    if (std::abs(gap) > o.fine_correspondence_m) {
      // turn the observation about the circle's axis by ±gap / r; keep the
      // sense that brings its tip-most points to the apex
      Pose best = X_NO;
      double best_err = std::abs(gap);
      for (double sgn : {-1.0, 1.0}) {
        const Pose cand = TurnAboutCircleAxis(g_, sgn * gap / rad) * X_NO;
        const double err = std::abs(g_.tip_length_m - tip_most(cand));
        if (err < best_err) best = cand, best_err = err;
      }
      X_NO = best;
    }
    T = ToMm(X_NO);
    stages(src, &T, 3.0 * o.fine_correspondence_m, true, &r.iterations_tip);  // the weighted run's settling decides
    score(FromMm(T).inverse(), &r);
    if (r.tip_points < o.min_tip_points) {
      std::ostringstream m;
      m << "ICP: the tip is not visible: " << r.tip_points << " observed points within " << o.tip_region_m * 1e3
        << " mm of the fitted tip, fewer than " << o.min_tip_points;
      r.message = m.str();
      return r;
    }
    pcl::PointCloud<pcl::PointNormal>::Ptr weighted(new pcl::PointCloud<pcl::PointNormal>(*src));
    const int extra = static_cast<int>(std::lround(o.tip_weight)) - 1;
    X_NO = FromMm(T);
    for (size_t i = 0; i < cloud_O.size(); ++i)
      if ((X_NO * cloud_O[i] - tip).norm() < o.tip_region_m)
        for (int k = 0; k < extra; ++k) weighted->push_back((*src)[i]);
    // The weighted points' pull along the taper is slow and their
    // correspondences can alternate between two sets, so PCL's criteria may
    // not fire: converged here means that ten more iterations move the
    // fitted tip by less than tip_settle_m.
    run(weighted, &T, o.fine_correspondence_m, true, &r.iterations_tip, true, 3 * o.max_iterations);
    const Eigen::Vector3d tip_before = FromMm(T).inverse() * tip;
    Eigen::Matrix4f T_more = T;
    run(weighted, &T_more, o.fine_correspondence_m, true, &r.iterations_tip, true, 10);
    const double settle = (FromMm(T_more).inverse() * tip - tip_before).norm();
    conv = settle < o.tip_settle_m;
    r.X_ON = FromMm(T).inverse();
    r.converged = conv;
    score(r.X_ON, &r);
    if (!conv) {
      std::ostringstream m;
      m << "ICP's tip-weighted pass did not converge: after " << 3 * o.max_iterations
        << " iterations ten more still move the tip " << settle * 1e6 << " µm (limit " << o.tip_settle_m * 1e6 << " µm)";
      r.message = m.str();
      return r;
    }
  }
  if (r.inlier_fraction < o.min_inlier_fraction || r.inlier_rms_m > o.max_inlier_rms_m) {
    std::ostringstream m;
    m << "ICP: fit refused: " << 100.0 * r.inlier_fraction << " % of the points within "
      << o.inlier_distance_m * 1e6 << " µm of the model (needs " << 100.0 * o.min_inlier_fraction
      << " %), inlier RMS " << r.inlier_rms_m * 1e6 << " µm (limit " << o.max_inlier_rms_m * 1e6 << " µm)";
    r.message = m.str();
    return r;
  }
  r.ok = true;
  return r;
}

IcpResult NeedleRegistration::RegisterMultiStart(const std::vector<Eigen::Vector3d>& cloud_O, const Pose& X_ON_guess,
                                                 const std::vector<double>& slides_m, const IcpOptions& o) const {
  // the needle turned about its circle's axis: its points move s along the
  // arc; the starts registered side by side (each alone: the model and its
  // search tree are only read), the best taken in the starts' order
  std::vector<Pose> starts{X_ON_guess};
  for (double s : slides_m)
    if (s != 0.0) starts.push_back(X_ON_guess * TurnAboutCircleAxis(g_, s / g_.radius_m()));
  std::vector<IcpResult> fits(starts.size());
  ParallelChunks(OctThreads(), static_cast<int>(starts.size()), 1, [&](int, int i0, int i1) {
    for (int i = i0; i < i1; ++i) fits[i] = Register(cloud_O, starts[i], o);
  });
  IcpResult best = fits[0];
  for (size_t i = 1; i < fits.size(); ++i) {
    const IcpResult& r = fits[i];
    const bool better = (r.ok && !best.ok) ||
                        (r.ok == best.ok && (r.inlier_fraction > best.inlier_fraction + 1e-3 ||
                                             (std::abs(r.inlier_fraction - best.inlier_fraction) <= 1e-3 &&
                                              r.inlier_rms_m < best.inlier_rms_m)));
    if (better) best = r;
  }
  return best;
}

}  // namespace octsuture
