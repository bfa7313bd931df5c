// Needle segmentation in an OCT volume: MIP, threshold, driver clip, largest
// connected component (OpenCV), the voxels under it, saturation artefacts
// removed, voxel-grid downsampling and statistical outlier removal (PCL).
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <memory>
#include <sstream>
#include <stdexcept>

#include <flann/flann.hpp>
#include <opencv2/imgproc.hpp>
#include <pcl/filters/voxel_grid.h>
#include <pcl/point_cloud.h>
#include <pcl/point_types.h>

#include "octsuture/perception/needle_perception.h"
#include "outlier_filters.h"
#include "octsuture/output_file.h"

namespace octsuture {
namespace {

std::string Mm2(double m2) {
  char b[32];
  std::snprintf(b, sizeof b, "%.3f mm²", m2 * 1e6);
  return b;
}

using Cloud = pcl::PointCloud<pcl::PointXYZ>;

// The points of `in` whose flag is set, in order.
Cloud::Ptr Kept(const Cloud& in, const std::vector<char>& keep) {
  Cloud::Ptr out(new Cloud);
  out->reserve(in.size());
  for (size_t i = 0; i < in.size(); ++i)
    if (keep[i]) out->push_back(in[i]);
  return out;
}

}  // namespace

// PCL's kd-tree over a cloud (pcl::KdTreeFLANN's: FLANN's single kd-tree
// of at most 15 points a leaf over the points' x, y, z, searched exactly),
// asked for the nearest neighbours of a stretch of the cloud's own points in
// one FLANN search: PCL's filters search once per point, and each FLANN
// search opens and closes an OpenMP team. Each point's neighbours and their
// order are those of a search of its own.
namespace {
class CloudKdTree {
 public:
  explicit CloudKdTree(const Cloud& cloud) : xyz_(3 * cloud.size()) {
    for (size_t i = 0; i < cloud.size(); ++i) {
      const auto& p = cloud[i];
      if (!std::isfinite(p.x) || !std::isfinite(p.y) || !std::isfinite(p.z))
        throw std::invalid_argument("segmentation: a point of the needle's cloud is not finite");
      xyz_[3 * i] = p.x, xyz_[3 * i + 1] = p.y, xyz_[3 * i + 2] = p.z;
    }
    if (!cloud.empty()) {
      index_ = std::make_unique<flann::Index<flann::L2_Simple<float>>>(flann::Matrix<float>(xyz_.data(), cloud.size(), 3),
                                                                       flann::KDTreeSingleIndexParams(15));
      index_->buildIndex();
    }
  }
  // the k nearest neighbours of points i0 … i1 − 1 and their squared
  // distances, k per point in nn and d2; k is cut to the cloud's size and
  // returned
  int OwnNeighbours(int i0, int i1, int k, std::vector<int>* nn, std::vector<float>* d2) const {
    k = std::min(k, static_cast<int>(xyz_.size() / 3));
    const int rows = i1 - i0;
    if (k <= 0 || rows <= 0) return std::max(k, 0);
    nn->resize(static_cast<size_t>(rows) * k);
    d2->resize(static_cast<size_t>(rows) * k);
    const flann::Matrix<float> queries(const_cast<float*>(xyz_.data()) + 3 * static_cast<size_t>(i0), rows, 3);
    flann::Matrix<int> indices(nn->data(), rows, k);
    flann::Matrix<float> dists(d2->data(), rows, k);
    index_->knnSearch(queries, indices, dists, k, flann::SearchParams(-1, 0.0f));
    return k;
  }

 private:
  std::vector<float> xyz_;
  std::unique_ptr<flann::Index<flann::L2_Simple<float>>> index_;
};
}  // namespace

// Statistical outlier removal (PCL's StatisticalOutlierRemoval, on every
// core): a point goes where its mean distance to its k nearest neighbours
// exceeds the mean of those over the cloud by stddev_mul standard
// deviations.  The neighbours come from PCL's own search in the same order,
// and the sums run in the same order, so the points kept are PCL's.
std::vector<char> StatisticalInliers(const Cloud::Ptr& cloud, int k, double stddev_mul, int threads) {
  const CloudKdTree tree(*cloud);
  const int n = static_cast<int>(cloud->size());
  std::vector<float> mean_distance(n, 0.0f);
  std::vector<char> valid(n, 0);
  ParallelChunks(threads, n, 256, [&](int, int i0, int i1) {
    std::vector<int> nn;
    std::vector<float> d2;
    // (k + 1: the point itself comes first; fewer in a cloud of k points or fewer)
    const int kk = tree.OwnNeighbours(i0, i1, k + 1, &nn, &d2), m = kk - 1;
    if (m <= 0) return;
    for (int i = i0; i < i1; ++i) {
      const float* d = d2.data() + static_cast<size_t>(i - i0) * kk;
      double sum = 0.0;
      for (int j = 1; j <= m; ++j) sum += std::sqrt(d[j]);
      mean_distance[i] = static_cast<float>(sum / m);
      valid[i] = 1;
    }
  });
  double sum = 0.0, sum_sq = 0.0;
  int count = 0;
  for (int i = 0; i < n; ++i) {
    sum += mean_distance[i], sum_sq += mean_distance[i] * mean_distance[i];
    count += valid[i];
  }
  const double mean = sum / count, stddev = std::sqrt((sum_sq - sum * sum / count) / (count - 1.0));
  const double threshold = mean + stddev_mul * stddev;
  std::vector<char> keep(n);
  for (int i = 0; i < n; ++i) keep[i] = !(mean_distance[i] > threshold);
  return keep;
}

// Radius outlier removal (PCL's RadiusOutlierRemoval on a dense cloud, on
// every core): a point stays where its min_neighbours-th nearest neighbour
// (itself not counted) lies within radius.
std::vector<char> RadiusInliers(const Cloud::Ptr& cloud, double radius, int min_neighbours, int threads) {
  const CloudKdTree tree(*cloud);
  const int n = static_cast<int>(cloud->size()), k = min_neighbours + 1;
  const double r2 = radius * radius;
  std::vector<char> keep(n, 0);
  ParallelChunks(threads, n, 256, [&](int, int i0, int i1) {
    std::vector<int> nn;
    std::vector<float> d2;
    if (tree.OwnNeighbours(i0, i1, k, &nn, &d2) != k) return;
    for (int i = i0; i < i1; ++i) keep[i] = !(r2 < d2[static_cast<size_t>(i - i0) * k + k - 1]);
  });
  return keep;
}


SegmentationResult SegmentNeedle(const Volume8& v, const SegmentationOptions& o,
                                 const std::optional<MipHalfPlane>& keep) {
  SegmentationResult r;
  if (v.depth <= 0 || v.ascans <= 1 || v.bscans <= 1 || v.voxels.size() != static_cast<size_t>(v.depth) * v.ascans * v.bscans) {
    r.message = "segmentation: the volume is empty or its size does not match its voxels";
    return r;
  }
  const int rows = v.bscans, cols = v.ascans;
  r.rows = rows, r.cols = cols;
  const double dx = std::abs(v.pattern.LateralStep_m()), dz = std::abs(v.pattern.BscanStep_m());
  const double px = std::sqrt(dx * dz);  // a MIP pixel's mean edge (m)

  // 1. projection map and brightness threshold
  r.mip = DepthMip(v);
  cv::Mat mip(rows, cols, CV_8U, r.mip.data());
  cv::Mat bin;
  cv::threshold(mip, bin, o.mip_threshold - 1, 255, cv::THRESH_BINARY);
  r.binary.assign(bin.data, bin.data + static_cast<size_t>(rows) * cols);

  // 2. the driver: the part of the bright mask wider than any needle wire
  // (its shank and jaws, or their complex-conjugate image), with a margin;
  // then the side of a given line
  cv::Mat dist;
  cv::distanceTransform(bin, dist, cv::DIST_L2, cv::DIST_MASK_PRECISE);
  cv::Mat core = dist > 0.5 * o.driver_min_width_m / px;
  cv::Mat clipped = bin.clone();
  if (cv::countNonZero(core) > 0) {
    cv::Mat not_core = core == 0, to_core;
    cv::distanceTransform(not_core, to_core, cv::DIST_L2, cv::DIST_MASK_PRECISE);
    const float reach = static_cast<float>((0.5 * o.driver_min_width_m + o.driver_margin_m) / px);
    cv::Mat driver = to_core <= reach;
    r.driver_pixels = cv::countNonZero(driver & bin);
    clipped.setTo(0, driver);
  }
  if (keep) {
    for (int b = 0; b < rows; ++b)
      for (int a = 0; a < cols; ++a) {
        const Eigen::Vector2d p = v.pattern.Lateral(a, b);
        if ((p - keep->point_m).dot(keep->normal) < 0.0) clipped.at<std::uint8_t>(b, a) = 0;
      }
  }
  r.clipped.assign(clipped.data, clipped.data + static_cast<size_t>(rows) * cols);

  // 3. the largest connected component
  cv::Mat labels, stats, centroids;
  const int n = cv::connectedComponentsWithStats(clipped, labels, stats, centroids, 8, CV_32S);
  int best = -1, best_area = 0;
  for (int l = 1; l < n; ++l)
    if (stats.at<int>(l, cv::CC_STAT_AREA) > best_area) best = l, best_area = stats.at<int>(l, cv::CC_STAT_AREA);
  r.component_pixels = best_area;
  r.component.assign(static_cast<size_t>(rows) * cols, 0);
  const double area_m2 = best_area * dx * dz;
  if (best < 0 || area_m2 < o.min_component_area_m2) {
    r.message = "segmentation: no needle in the volume: the largest bright region (MIP ≥ " +
                std::to_string(o.mip_threshold) + ", driver removed) covers " + Mm2(area_m2) + ", less than " +
                Mm2(o.min_component_area_m2);
    return r;
  }
  for (int b = 0; b < rows; ++b)
    for (int a = 0; a < cols; ++a)
      if (labels.at<int>(b, a) == best) r.component[static_cast<size_t>(b) * cols + a] = 255;

  // 4. the voxels under the component, and the saturation artefacts: rows
  // of bright voxels along a B-scan that reach toward its edge, and A-scans
  // bright over more depth than a surface return can be
  const int line_min = std::max(2, static_cast<int>(std::lround(o.line_min_length_m / dx)));
  const int edge = static_cast<int>(std::lround(o.line_edge_margin_m / dx));
  const int sat_max = std::max(1, static_cast<int>(std::lround(o.saturated_ascan_depth_m / v.depth_pixel_m)));
  const std::uint8_t T = static_cast<std::uint8_t>(std::clamp(o.voxel_threshold, 1, 255));
  const int d_min = std::clamp(static_cast<int>(std::ceil(o.min_depth_m / v.depth_pixel_m)), 0, v.depth);
  // each B-scan on its own (on the cores the OCT's processing uses: the
  // scans stand still meanwhile), its points in order
  struct Bscan {
    std::vector<Eigen::Vector3d> pts;
    int under = 0, saturated = 0, lines = 0;
  };
  std::vector<Bscan> per(rows);
  const int threads = OctThreads();
  ParallelChunks(threads, rows, 4, [&](int, int b0, int b1) {
    std::vector<int> run(v.depth), start(v.depth);
    std::vector<char> line(v.depth);
    for (int b = b0; b < b1; ++b) {
      Bscan& out = per[b];
      bool any = false;
      for (int a = 0; a < cols && !any; ++a) any = r.component[static_cast<size_t>(b) * cols + a] != 0;
      if (!any) continue;
      // per depth row of this B-scan: is there a run of bright voxels
      // line_min long that starts or ends within `edge` of the B-scan's ends?
      std::fill(run.begin(), run.end(), 0);
      std::fill(line.begin(), line.end(), 0);
      bool open = false;  // a run may be under way (some run[d] > 0)
      for (int a = 0; a < cols; ++a) {
        const std::uint8_t* col = &v.voxels[(static_cast<size_t>(b) * cols + a) * v.depth];
        // most columns of a B-scan hold nothing bright: with no run under
        // way such a column changes nothing (a cheap maximum finds them)
        std::uint8_t top = 0;
        for (int d = 0; d < v.depth; ++d) top = std::max(top, col[d]);
        const bool bright_here = top >= T;
        if (!bright_here && !open) continue;
        open = bright_here;
        for (int d = 0; d < v.depth; ++d) {
          if (col[d] >= T) {
            if (run[d] == 0) start[d] = a;
            ++run[d];
            if (run[d] >= line_min && (start[d] <= edge)) line[d] = 1;
          } else {
            if (run[d] >= line_min && a - 1 >= cols - 1 - edge) line[d] = 1;
            run[d] = 0;
          }
        }
      }
      for (int d = 0; d < v.depth; ++d)
        if (run[d] >= line_min) line[d] = 1;  // runs to the last A-scan
      for (int a = 0; a < cols; ++a) {
        if (!r.component[static_cast<size_t>(b) * cols + a]) continue;
        const std::uint8_t* col = &v.voxels[(static_cast<size_t>(b) * cols + a) * v.depth];
        int bright = 0;
        for (int d = 0; d < v.depth; ++d) bright += col[d] >= T;
        out.under += bright;
        if (bright > sat_max) {
          out.saturated += bright;
          continue;
        }
        for (int d = d_min; d < v.depth; ++d) {
          if (col[d] < T) continue;
          if (line[d]) {
            ++out.lines;
            continue;
          }
          out.pts.push_back(v.PointO(d, a, b));
        }
      }
    }
  });
  size_t total = 0;
  for (const Bscan& p : per) total += p.pts.size();
  std::vector<Eigen::Vector3d> pts;
  pts.reserve(total);
  for (const Bscan& p : per) {
    pts.insert(pts.end(), p.pts.begin(), p.pts.end());
    r.voxels_under_component += p.under, r.removed_saturated_voxels += p.saturated, r.removed_line_voxels += p.lines;
  }

  // 5. downsampling and statistical outlier removal (PCL's search), in mm
  Cloud::Ptr cloud(new Cloud);
  cloud->reserve(pts.size());
  for (const Eigen::Vector3d& p : pts)
    cloud->push_back(pcl::PointXYZ(static_cast<float>(p.x() * 1e3), static_cast<float>(p.y() * 1e3),
                                   static_cast<float>(p.z() * 1e3)));
  if (o.leaf_m > 0.0 && !cloud->empty()) {
    pcl::VoxelGrid<pcl::PointXYZ> grid;
    grid.setInputCloud(cloud);
    const float leaf = static_cast<float>(o.leaf_m * 1e3);
    grid.setLeafSize(leaf, leaf, leaf);
    Cloud::Ptr down(new Cloud);
    grid.filter(*down);
    cloud = down;
  }
  if (static_cast<int>(cloud->size()) > o.outlier_neighbours) {
    Cloud::Ptr kept = Kept(*cloud, StatisticalInliers(cloud, o.outlier_neighbours, o.outlier_stddev, threads));
    r.removed_outliers = static_cast<int>(cloud->size() - kept->size());
    cloud = kept;
  }
  // and small isolated clusters the statistics keep (a pair of stray voxels
  // are each other's neighbours)
  if (o.isolated_radius_m > 0.0 && !cloud->empty()) {
    Cloud::Ptr kept =
        Kept(*cloud, RadiusInliers(cloud, o.isolated_radius_m * 1e3, o.isolated_min_neighbours, threads));
    r.removed_outliers += static_cast<int>(cloud->size() - kept->size());
    cloud = kept;
  }
  r.cloud_O.reserve(cloud->size());
  for (const pcl::PointXYZ& p : *cloud) r.cloud_O.emplace_back(p.x * 1e-3, p.y * 1e-3, p.z * 1e-3);
  if (r.cloud_O.empty()) {
    r.message = "segmentation: no surface voxels (≥ " + std::to_string(o.voxel_threshold) +
                ") under the needle's projection after the saturation artefacts were removed";
    return r;
  }
  r.ok = true;
  return r;
}

void WriteCloudPly(const std::vector<Eigen::Vector3d>& cloud, const std::string& path) {
  OutputFile file(path);
  std::ostream& f = file.stream();
  f << "ply\nformat ascii 1.0\ncomment octsuture point cloud, mm\nelement vertex " << cloud.size()
    << "\nproperty float x\nproperty float y\nproperty float z\nend_header\n";
  for (const Eigen::Vector3d& p : cloud) f << p.x() * 1e3 << ' ' << p.y() * 1e3 << ' ' << p.z() * 1e3 << '\n';
  file.Commit();
}

}  // namespace octsuture
