// The segmentation's outlier filters (PCL's StatisticalOutlierRemoval and
// RadiusOutlierRemoval on a dense cloud, on the OCT's threads): the flags of
// the points each keeps, in the cloud's order.
#pragma once

#include <vector>

#include <pcl/point_cloud.h>
#include <pcl/point_types.h>

namespace octsuture {

// A point goes where its mean distance to its k nearest neighbours exceeds
// the mean of those over the cloud by stddev_mul standard deviations. The
// neighbours are PCL's kd-tree's, in its order, and the sums run in PCL's
// order, so the points kept are PCL's.
std::vector<char> StatisticalInliers(const pcl::PointCloud<pcl::PointXYZ>::Ptr& cloud, int k, double stddev_mul,
                                     int threads);
// A point stays where its min_neighbours-th nearest neighbour (itself not
// counted) lies within radius.
std::vector<char> RadiusInliers(const pcl::PointCloud<pcl::PointXYZ>::Ptr& cloud, double radius, int min_neighbours,
                                int threads);

}  // namespace octsuture
