// The segmentation's outlier filters against PCL's own filters on the same
// clouds: the same points kept.
#include <random>
#include <vector>

#include <gtest/gtest.h>
#include <pcl/filters/radius_outlier_removal.h>
#include <pcl/filters/statistical_outlier_removal.h>

#include "src/perception/outlier_filters.h"

namespace octsuture {
namespace {

using Cloud = pcl::PointCloud<pcl::PointXYZ>;

// a needle-like band of dense points on a 20 µm grid (in mm, as the
// segmentation's cloud), with points scattered around it and a few clusters
// too small to pass the radius filter
Cloud::Ptr BandWithOutliers(unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> jitter(-0.004f, 0.004f), wide(-1.0f, 1.0f);
  Cloud::Ptr c(new Cloud);
  for (int i = 0; i < 60; ++i)
    for (int j = 0; j < 12; ++j)
      for (int k = 0; k < 3; ++k) c->push_back({0.02f * static_cast<float>(i) + jitter(rng), 0.02f * static_cast<float>(j) + jitter(rng), 0.02f * static_cast<float>(k) + jitter(rng)});
  for (int i = 0; i < 80; ++i) c->push_back({wide(rng) + 0.6f, wide(rng), wide(rng)});
  for (int g = 0; g < 5; ++g) {
    const float x = wide(rng) + 0.6f, y = wide(rng) + 1.5f, z = wide(rng);
    for (int i = 0; i < 4; ++i) c->push_back({x + 0.01f * static_cast<float>(i), y, z});
  }
  std::shuffle(c->points.begin(), c->points.end(), rng);
  c->width = static_cast<std::uint32_t>(c->size());
  c->height = 1;
  return c;
}

std::vector<char> Flags(const Cloud& c, const pcl::Indices& kept) {
  std::vector<char> f(c.size(), 0);
  for (int i : kept) f[i] = 1;
  return f;
}

TEST(OutlierFilters, KeepPclsPoints) {
  for (unsigned seed : {1u, 2u, 3u}) {
    const Cloud::Ptr c = BandWithOutliers(seed);
    for (int threads : {1, 2}) {
      pcl::StatisticalOutlierRemoval<pcl::PointXYZ> sor;
      sor.setInputCloud(c);
      sor.setMeanK(16);
      sor.setStddevMulThresh(2.0);
      pcl::Indices sor_kept;
      sor.filter(sor_kept);
      const std::vector<char> sor_flags = StatisticalInliers(c, 16, 2.0, threads);
      EXPECT_EQ(sor_flags, Flags(*c, sor_kept)) << "seed " << seed << ", " << threads << " threads";
      EXPECT_LT(sor_kept.size(), c->size()) << "the statistical filter removed nothing: the case tests nothing";

      pcl::RadiusOutlierRemoval<pcl::PointXYZ> ror;
      ror.setInputCloud(c);
      ror.setRadiusSearch(0.08);
      ror.setMinNeighborsInRadius(8);
      pcl::Indices ror_kept;
      ror.filter(ror_kept);
      const std::vector<char> ror_flags = RadiusInliers(c, 0.08, 8, threads);
      EXPECT_EQ(ror_flags, Flags(*c, ror_kept)) << "seed " << seed << ", " << threads << " threads";
      EXPECT_LT(ror_kept.size(), c->size()) << "the radius filter removed nothing: the case tests nothing";
    }
  }
}

}  // namespace
}  // namespace octsuture
