// PCL's supervoxels and LCCP on a discern frame (lccp_baseline.h).

#include "tests/bench/lccp_baseline.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>
#include <string>
#include <utility>

#include "absl/status/status.h"
#include "core/regionlets/frame_data.h"
#include "pcl/point_cloud.h"
#include "pcl/point_types.h"
#include "pcl/segmentation/lccp_segmentation.h"
#include "pcl/segmentation/supervoxel_clustering.h"

namespace discern::bench {

struct PclCloud {
  pcl::PointCloud<pcl::PointXYZRGBA>::Ptr cloud;
};

absl::StatusOr<LccpInput> PrepareLccpInput(const RgbdFrame& frame) {
  regionlets::FrameDataOptions options;
  options.range_target_width = 0;  // every point
  absl::StatusOr<regionlets::FrameData> data =
      regionlets::PrepareFrame(frame, options);
  if (!data.ok()) return data.status();
  if (!data->has_range) {
    return absl::InvalidArgumentError(
        "LCCP needs range data; the frame is colour-only");
  }
  LccpInput in;
  in.data = std::move(*data);
  const PointCloud& src = in.data.cloud;
  auto cloud = std::make_shared<PclCloud>();
  cloud->cloud.reset(new pcl::PointCloud<pcl::PointXYZRGBA>);
  cloud->cloud->width = static_cast<uint32_t>(src.width);
  cloud->cloud->height = static_cast<uint32_t>(src.height);
  cloud->cloud->is_dense = false;
  cloud->cloud->points.resize(src.size());
  const float nan = std::numeric_limits<float>::quiet_NaN();
  for (size_t i = 0; i < src.size(); ++i) {
    pcl::PointXYZRGBA& p = (*cloud->cloud)[i];
    const Eigen::Vector3f& q = src.points[i];
    const bool valid =
        std::isfinite(q.x()) && std::isfinite(q.y()) && std::isfinite(q.z());
    p.x = valid ? q.x() : nan;
    p.y = valid ? q.y() : nan;
    p.z = valid ? q.z() : nan;
    p.r = p.g = p.b = 128;
    p.a = 255;
    const int32_t px =
        in.data.pixel_of_point.empty() ? -1 : in.data.pixel_of_point[i];
    if (px >= 0 && in.data.has_color) {
      const cv::Vec3b c = in.data.rgb.at<cv::Vec3b>(px / in.data.rgb.cols,
                                                    px % in.data.rgb.cols);
      p.r = c[0];
      p.g = c[1];
      p.b = c[2];
    }
  }
  in.cloud = std::move(cloud);
  return in;
}

absl::StatusOr<std::vector<uint32_t>> RunLccp(const LccpInput& in,
                                              const LccpParams& params) {
  using PointT = pcl::PointXYZRGBA;
  if (in.cloud == nullptr || in.cloud->cloud == nullptr) {
    return absl::InvalidArgumentError(
        "RunLccp: no cloud (use PrepareLccpInput)");
  }
  if (!(params.voxel_resolution_m > 0) ||
      !(params.seed_resolution_m > params.voxel_resolution_m)) {
    return absl::InvalidArgumentError(
        "RunLccp: want 0 < voxel_resolution_m < seed_resolution_m");
  }
  pcl::SupervoxelClustering<PointT> super(params.voxel_resolution_m,
                                          params.seed_resolution_m);
  super.setUseSingleCameraTransform(params.single_camera_transform);
  super.setInputCloud(in.cloud->cloud);
  super.setColorImportance(params.color_importance);
  super.setSpatialImportance(params.spatial_importance);
  super.setNormalImportance(params.normal_importance);
  std::map<uint32_t, pcl::Supervoxel<PointT>::Ptr> clusters;
  super.extract(clusters);
  if (params.supervoxel_refinement) super.refineSupervoxels(2, clusters);
  std::vector<uint32_t> labels(in.cloud->cloud->size(), 0);
  if (clusters.empty()) return labels;  // no valid point
  std::multimap<uint32_t, uint32_t> adjacency;
  super.getSupervoxelAdjacency(adjacency);

  pcl::LCCPSegmentation<PointT> lccp;
  lccp.setConcavityToleranceThreshold(params.concavity_tolerance_deg);
  lccp.setSanityCheck(params.sanity_criterion);
  lccp.setSmoothnessCheck(true, params.voxel_resolution_m,
                          params.seed_resolution_m,
                          params.smoothness_threshold);
  lccp.setKFactor(params.k_factor);
  lccp.setInputSupervoxels(clusters, adjacency);
  lccp.setMinSegmentSize(params.min_segment_size);
  lccp.segment();
  pcl::PointCloud<pcl::PointXYZL>::Ptr labeled = super.getLabeledCloud();
  lccp.relabelCloud(*labeled);
  if (labeled->size() != labels.size()) {
    return absl::InternalError(
        "RunLccp: labelled cloud has " + std::to_string(labeled->size()) +
        " points, input " + std::to_string(labels.size()));
  }
  for (size_t i = 0; i < labels.size(); ++i) labels[i] = (*labeled)[i].label;
  return labels;
}

cv::Mat LccpPixelLabels(const LccpInput& in,
                        const std::vector<uint32_t>& labels) {
  const cv::Mat& owner = in.data.owner;
  cv::Mat out(owner.size(), CV_32SC1, cv::Scalar(-1));
  for (int y = 0; y < owner.rows; ++y) {
    for (int x = 0; x < owner.cols; ++x) {
      const int32_t p = owner.at<int32_t>(y, x);
      if (p < 0 || static_cast<size_t>(p) >= labels.size() || labels[p] == 0)
        continue;
      out.at<int32_t>(y, x) = static_cast<int32_t>(labels[p]) - 1;
    }
  }
  return out;
}

cv::Mat LccpObjectLabels(const cv::Mat& pixel_labels) {
  struct Extent {
    int pixels = 0, x0 = std::numeric_limits<int>::max(), x1 = -1,
        y0 = std::numeric_limits<int>::max(), y1 = -1;
  };
  std::map<int32_t, Extent> segs;
  for (int y = 0; y < pixel_labels.rows; ++y) {
    for (int x = 0; x < pixel_labels.cols; ++x) {
      const int32_t l = pixel_labels.at<int32_t>(y, x);
      if (l < 0) continue;
      Extent& e = segs[l];
      ++e.pixels;
      e.x0 = std::min(e.x0, x);
      e.x1 = std::max(e.x1, x);
      e.y0 = std::min(e.y0, y);
      e.y1 = std::max(e.y1, y);
    }
  }
  cv::Mat out(pixel_labels.size(), CV_32SC1, cv::Scalar(0));
  for (int y = 0; y < pixel_labels.rows; ++y) {
    for (int x = 0; x < pixel_labels.cols; ++x) {
      const int32_t l = pixel_labels.at<int32_t>(y, x);
      if (l < 0) continue;
      const Extent& e = segs[l];
      if (e.pixels >= 500 && e.pixels <= 60000 &&
          2 * (e.x1 - e.x0 + 1) <= pixel_labels.cols &&
          2 * (e.y1 - e.y0 + 1) <= pixel_labels.rows) {
        out.at<int32_t>(y, x) = l + 1;
      }
    }
  }
  return out;
}

}  // namespace discern::bench
