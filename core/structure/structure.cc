#include "core/structure/structure.h"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <numeric>
#include <thread>

#include "absl/strings/str_cat.h"
#include "core/common/cancel.h"
#include "core/common/status_macros.h"
#include "core/geometry/range_projection.h"
#include "core/regionlets/build_regionlets.h"
#include "core/regionlets/frame_data.h"
#include "core/scoring/scoring.h"
#include "core/segmentation/graph_segmentation.h"
#include "core/segmentation/image_graph.h"
#include "core/segmentation/parallel.h"
#include "core/segmentation/range_graph.h"
#include "core/structure/internal/options_internal.h"
#include "core/structure/ranking.h"
#include "opencv2/imgproc.hpp"

namespace discern::structure {
namespace {

using Clock = std::chrono::steady_clock;

double MsSince(Clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
}

}  // namespace

regionlets::FrameDataOptions FrameDataOptionsOf(const StructureOptions& o) {
  regionlets::FrameDataOptions f;
  f.range_target_width = o.range_target_width;
  f.visibility_relative_jump = static_cast<float>(o.visibility_relative_jump);
  f.paint.spacing_factor = static_cast<float>(o.paint_spacing_factor);
  f.paint.max_radius_px = static_cast<float>(o.paint_max_radius_px);
  f.paint.max_relative_jump = static_cast<float>(o.range_max_relative_jump);
  return f;
}

segmentation::RangeGraphOptions RangeGraphOptionsOf(const StructureOptions& o) {
  segmentation::RangeGraphOptions r;
  r.max_neighbors = o.range_max_neighbors;
  r.window_radius_cells = o.range_window_radius_cells;
  r.max_relative_jump = static_cast<float>(o.range_max_relative_jump);
  r.normal_weight = static_cast<float>(o.range_normal_weight);
  r.feature_scale = static_cast<float>(o.range_feature_scale);
  r.concavity_weight = static_cast<float>(o.range_concavity_weight);
  r.num_threads = o.num_threads;
  return r;
}

regionlets::RegionletOptions RegionletOptionsOf(const StructureOptions& o) {
  regionlets::RegionletOptions r;
  r.min_pixels = o.min_regionlet_pixels;
  r.min_points = o.min_regionlet_points;
  r.subregionlet_divisor = o.subregionlet_divisor;
  r.min_cell_fill = static_cast<float>(o.min_cell_fill);
  r.min_cell_points = o.min_cell_points;
  r.merge_iou = o.merge_iou;
  r.num_threads = o.num_threads;
  return r;
}

scoring::ScoringOptions ScoringOptionsOf(const StructureOptions& o) {
  scoring::ScoringOptions s;
  s.w_appearance = o.w_appearance;
  s.w_shape = o.w_shape;
  s.w_self_continuity = o.w_self_continuity;
  s.w_verticality = o.w_verticality;
  s.w_compactness = o.w_compactness;
  s.w_pair_continuity = o.w_pair_continuity;
  s.w_concavity = o.w_concavity;
  s.w_projection = o.w_projection;
  s.w_alignment = o.w_alignment;
  s.w_color = o.w_color;
  s.w_surface = o.w_surface;
  s.shape_model = o.shape_model;
  s.size_min_m = o.size_min_m;
  s.size_max_m = o.size_max_m;
  s.scale_extent_per_depth = o.scale_extent_per_depth;
  s.noise = {o.noise_at_1m_m, o.noise_depth_exponent};
  s.concavity_mode = o.concavity_mode;
  s.convex_continuation = o.convex_continuation;
  s.combine_mode = o.combine_mode;
  s.feature_mean = o.feature_mean;
  s.appearance_log_weight = o.appearance_log_weight;
  s.control_grid = o.control_grid;
  s.num_threads = o.num_threads;
  return s;
}

RankingOptions RankingOptionsOf(const StructureOptions& o) {
  RankingOptions r;
  r.diversify = o.diversify;
  r.diversity_iou = o.diversity_iou;
  r.demote_fragments = o.demote_fragments;
  r.fragment_max_angle_deg = o.fragment_max_angle_deg;
  r.fragment_tolerance = o.fragment_tolerance;
  r.noise = {o.noise_at_1m_m, o.noise_depth_exponent};
  r.max_covered_fraction = o.max_covered_fraction;
  return r;
}

absl::Status Validate(const StructureOptions& o) {
  if (absl::Status s = ValidateRanges(o); !s.ok()) return s;
  if (!o.use_image && !o.use_range) {
    return absl::InvalidArgumentError(
        "use_image: at least one of use_image and use_range must be 1");
  }
  if (o.image_k_min > o.image_k_max) {
    return absl::InvalidArgumentError(
        absl::StrCat("image_k_min: ", o.image_k_min, " is above image_k_max ",
                     o.image_k_max));
  }
  if (o.range_k_min > o.range_k_max) {
    return absl::InvalidArgumentError(
        absl::StrCat("range_k_min: ", o.range_k_min, " is above range_k_max ",
                     o.range_k_max));
  }
  // Work budget: every threshold is a graph segmentation pass and adds its
  // segments to the regionlet hypotheses (compared pairwise for duplicates).
  // 100 a modality is ten times the defaults.
  constexpr double kMaxThresholds = 100;
  if ((o.image_k_max - o.image_k_min) / o.image_k_step + 1 > kMaxThresholds) {
    return absl::InvalidArgumentError(
        absl::StrCat("image_k_step: ", o.image_k_min, "..", o.image_k_max,
                     " by ", o.image_k_step, " is more than ", kMaxThresholds,
                     " image thresholds (the limit a modality)"));
  }
  if ((o.range_k_max - o.range_k_min) / o.range_k_step + 1 > kMaxThresholds) {
    return absl::InvalidArgumentError(
        absl::StrCat("range_k_step: ", o.range_k_min, "..", o.range_k_max,
                     " by ", o.range_k_step, " is more than ", kMaxThresholds,
                     " range thresholds (the limit a modality)"));
  }
  if (o.size_min_m > o.size_max_m) {
    return absl::InvalidArgumentError("size_min_m: is above size_max_m");
  }
  if (absl::Status s = regionlets::Validate(FrameDataOptionsOf(o)); !s.ok())
    return s;
  if (absl::Status s = segmentation::Validate(RangeGraphOptionsOf(o)); !s.ok())
    return s;
  if (absl::Status s = regionlets::Validate(RegionletOptionsOf(o)); !s.ok())
    return s;
  if (absl::Status s = Validate(RankingOptionsOf(o)); !s.ok()) return s;
  return scoring::Validate(ScoringOptionsOf(o));
}

absl::StatusOr<StructureResult> DiscoverStructures(
    const RgbdFrame& frame, const StructureOptions& options) {
  if (absl::Status s = Validate(options); !s.ok()) return s;
  // A colour-only frame is analysed image-only: no range segmentations, and
  // regionlets and their cells need no points.
  const StructureOptions* chosen = &options;
  StructureOptions image_only;
  if (frame.range_kind == RangeKind::kNone) {
    if (!options.use_image) {
      return absl::FailedPreconditionError(
          "use_image: 0 leaves only the range segmentations, and the frame has "
          "no range data (a depth image or a point cloud)");
    }
    image_only = options;
    image_only.use_range = 0;
    image_only.min_regionlet_points = 0;
    image_only.min_cell_points = 0;
    chosen = &image_only;
  }
  // A range-only frame (no colour image: `color` is a placeholder) is
  // analysed range-only: no image segmentations, and the colour cue is absent.
  StructureOptions range_only;
  if (!frame.has_color) {
    if (!options.use_range) {
      return absl::FailedPreconditionError(
          "use_range: 0 leaves only the image segmentations, and the frame has "
          "no colour image");
    }
    range_only = options;
    range_only.use_image = 0;
    chosen = &range_only;
  }
  const StructureOptions& o = *chosen;
  const Clock::time_point t_total = Clock::now();
  StructureResult result;
  auto stage = [&](const char* name, double ms) {
    result.timings.push_back({name, ms});
  };

  // The frame data (range points, projection, Z-buffer) on this thread and,
  // with two or more threads, the image graph (from the colour image alone) on
  // a helper, which then runs image thresholds (they need only the image
  // graph) while PrepareFrame is still running. Then the range graph with
  // every thread (its per-point features and edges split by rows), then the
  // image thresholds the helper did not take and every range threshold in one
  // parallel pass over the two shared sorted edge lists. Every threshold job
  // writes its own slot, so which thread runs it changes nothing. The frame is
  // checked first: the helper reads its colour image before PrepareFrame has
  // validated it.
  if (absl::Status s = Validate(frame); !s.ok()) return s;
  absl::StatusOr<regionlets::FrameData> data_or =
      absl::InternalError("frame data not built");
  absl::StatusOr<segmentation::SortedGraph> image_graph =
      absl::InternalError("image graph not built");
  absl::StatusOr<segmentation::RangeGraph> range_graph =
      absl::InternalError("range graph not built");
  double prepare_ms = 0.0, image_graph_ms = 0.0, range_graph_ms = 0.0;
  segmentation::ImageGraphOptions image_options;
  image_options.smoothing_sigma_px = o.image_smoothing_sigma_px;
  segmentation::RangeGraphOptions range_options = RangeGraphOptionsOf(o);
  const int width = frame.color.cols, height = frame.color.rows;
  const bool scaled = o.image_scale < 1.0;
  const cv::Size graph_size =
      scaled ? cv::Size(std::max(1, static_cast<int>(
                                        std::lround(width * o.image_scale))),
                        std::max(1, static_cast<int>(
                                        std::lround(height * o.image_scale))))
             : cv::Size(width, height);
  // The threshold jobs, image ones first: modality, k in full-resolution
  // units (reported), k and minimum size in the graph's units.
  std::vector<Modality> job_modality;
  std::vector<double> job_k, job_graph_k;
  std::vector<int> job_min_size;
  const double area_scale =
      scaled ? static_cast<double>(graph_size.area()) / (width * height) : 1.0;
  if (o.use_image) {
    for (double k : segmentation::ThresholdRange(o.image_k_min, o.image_k_max,
                                                 o.image_k_step)) {
      job_modality.push_back(Modality::kImage);
      job_k.push_back(k);
      job_graph_k.push_back(k * area_scale);
      job_min_size.push_back(std::max(
          1,
          static_cast<int>(std::lround(o.image_min_segment_px * area_scale))));
    }
  }
  const int num_image_jobs = static_cast<int>(job_k.size());
  if (o.use_range) {
    for (double k : segmentation::ThresholdRange(o.range_k_min, o.range_k_max,
                                                 o.range_k_step)) {
      job_modality.push_back(Modality::kRange);
      job_k.push_back(k);
      job_graph_k.push_back(k);
      job_min_size.push_back(o.range_min_segment_points);
    }
  }
  const int num_jobs = static_cast<int>(job_k.size());
  // Work budget, from the frame's size before any work: every threshold
  // writes a label per graph vertex and yields that segmentation's
  // hypotheses, so time and memory grow with vertices x thresholds. The range
  // vertices are the range data read at its stride (organized) or every
  // point. The limit is 100 thresholds a modality on a 640x480 frame (about
  // 300 MB and 2 s); a larger frame needs image_scale, range_target_width or
  // fewer thresholds.
  {
    constexpr double kMaxVertexThresholds = 6.4e7;
    double range_vertices = 0.0;
    if (o.use_range) {
      const bool organized = frame.range_kind == RangeKind::kDepthImage ||
                             frame.points.IsOrganized();
      const double rw = frame.range_kind == RangeKind::kDepthImage
                            ? frame.depth.cols
                            : frame.points.width;
      const double rh = frame.range_kind == RangeKind::kDepthImage
                            ? frame.depth.rows
                            : frame.points.height;
      const double stride =
          organized && o.range_target_width > 0 && rw > o.range_target_width
              ? std::floor(rw / o.range_target_width)
              : 1.0;
      range_vertices = organized
                           ? std::ceil(rw / stride) * std::ceil(rh / stride)
                           : static_cast<double>(frame.points.size());
    }
    const double work =
        static_cast<double>(graph_size.area()) * num_image_jobs +
        range_vertices * (num_jobs - num_image_jobs);
    if (work > kMaxVertexThresholds) {
      return absl::ResourceExhaustedError(absl::StrCat(
          "structure: ", graph_size.area(), " image graph pixels x ",
          num_image_jobs, " image thresholds + ", range_vertices,
          " range points x ", num_jobs - num_image_jobs,
          " range thresholds are ", work, " vertex passes, over the limit of ",
          kMaxVertexThresholds,
          "; lower structure.image_scale or structure.range_target_width, or "
          "use fewer thresholds"));
    }
  }
  auto job_of = [&](int i) {
    const segmentation::SortedGraph* graph = job_modality[i] == Modality::kImage
                                                 ? &*image_graph
                                                 : &range_graph->graph;
    return segmentation::ThresholdJob{graph, job_graph_k[i], job_min_size[i]};
  };
  // The image jobs are added first (by the helper, when there is one), so
  // their results come first.
  std::vector<segmentation::ThresholdJob> image_jobs, range_jobs;
  segmentation::ThresholdRunner runner;
  absl::Status image_jobs_status;
  cv::Mat graph_image;
  auto build_image_graph = [&] {
    const Clock::time_point t = Clock::now();
    // FrameData::rgb is the same ColorAsRgb(frame).
    graph_image = ColorAsRgb(frame);
    if (scaled) {
      cv::Mat small;
      cv::resize(graph_image, small, graph_size, 0, 0, cv::INTER_AREA);
      graph_image = small;
    }
    if (o.use_image) {
      image_graph = segmentation::BuildImageGraph(graph_image, image_options);
      if (image_graph.ok()) {
        for (int i = 0; i < num_image_jobs; ++i)
          image_jobs.push_back(job_of(i));
        image_jobs_status = runner.Add(image_jobs, 1);
      }
    }
    image_graph_ms = MsSince(t);
  };
  // With two or more threads the helper builds the image graph and then runs
  // image threshold passes (ThresholdRunner), one at a time, until
  // PrepareFrame has returned; it finishes the one it is running beside the
  // range graph (which starts at once, with every thread: its rows are taken
  // one at a time, so the helper's last pass only shares a core for a while).
  std::atomic<bool> prepare_done{false};
  {
    std::thread helper;
    if (segmentation::ResolveThreadCount(o.num_threads) >= 2) {
      helper = std::thread([&, token = CurrentCancelToken()] {
        const ScopedCancel scope(token);
        build_image_graph();
        runner.RunWhile(
            [&] { return !prepare_done.load(std::memory_order_acquire); });
      });
    } else {
      build_image_graph();
    }
    const Clock::time_point t = Clock::now();
    data_or = regionlets::PrepareFrame(frame, FrameDataOptionsOf(o));
    prepare_ms = MsSince(t);
    prepare_done.store(true, std::memory_order_release);
    if (data_or.ok() && o.use_range) {
      const Clock::time_point t = Clock::now();
      range_graph =
          segmentation::BuildRangeGraph(data_or->cloud, range_options);
      range_graph_ms = MsSince(t);
    }
    if (helper.joinable()) helper.join();
  }
  if (!data_or.ok()) return data_or.status();
  DISCERN_RETURN_IF_ERROR(CheckCancel("prepare_frame"));
  const regionlets::FrameData& data = *data_or;
  stage("prepare_frame", prepare_ms);
  if (o.use_image && !image_graph.ok()) return image_graph.status();
  if (o.use_range && !range_graph.ok()) return range_graph.status();
  stage("image_graph", image_graph_ms);
  stage("range_graph", range_graph_ms);

  // The passes the helper did not run and every range threshold, on every
  // thread over the two shared sorted edge lists.
  Clock::time_point t0 = Clock::now();
  if (!image_jobs_status.ok()) return image_jobs_status;
  for (int i = num_image_jobs; i < num_jobs; ++i)
    range_jobs.push_back(job_of(i));
  if (!range_jobs.empty()) {
    if (absl::Status s = runner.Add(range_jobs, o.num_threads); !s.ok())
      return s;
  }
  runner.Finish(o.num_threads);
  DISCERN_RETURN_IF_ERROR(CheckCancel("segmentation"));
  std::vector<segmentation::Segmentation> segs = runner.TakeResults();
  // Image labels stay at the graph's resolution: BuildRegionlets reads them
  // through its nearest-centre pixel map (no full-resolution copies).
  std::vector<regionlets::SegmentationInput> inputs;
  for (int i = 0; i < num_jobs; ++i) {
    segs[i].k = job_k[i];  // reported in full-resolution units
    const bool image = job_modality[i] == Modality::kImage;
    inputs.push_back(
        {job_modality[i], &segs[i], image ? graph_image.size() : cv::Size()});
  }
  stage("segmentation", MsSince(t0));

  t0 = Clock::now();
  absl::StatusOr<std::vector<regionlets::Regionlet>> regs =
      regionlets::BuildRegionlets(data, inputs, RegionletOptionsOf(o));
  if (!regs.ok()) return regs.status();
  DISCERN_RETURN_IF_ERROR(CheckCancel("regionlets"));
  stage("regionlets", MsSince(t0));

  t0 = Clock::now();
  absl::StatusOr<std::vector<scoring::RegionletScore>> scores =
      scoring::ScoreRegionlets(data, *regs, ScoringOptionsOf(o));
  if (!scores.ok()) return scores.status();
  stage("scoring", MsSince(t0));

  // Ranking (ranking.h: plain by score or diversified) and the scene
  // segmentation: each pixel to the highest-ranked regionlet containing it.
  t0 = Clock::now();
  const int n = static_cast<int>(regs->size());
  // The ranking beside the pixel at which each point of the frame's own range
  // data is seen (projection and visibility against the painted owner), for
  // the point labels. The points are FrameData's cloud, or when that was
  // subsampled, the whole frame cloud FrameData keeps; they are projected in
  // chunks (ProjectPoint, ProjectPoints' own per-point expression) without
  // keeping the projections. Each task writes its own slots.
  absl::StatusOr<Ranking> ranking = absl::InternalError("ranking not run");
  const bool subsampled = data.range_stride != 1;
  const PointCloud& own = subsampled ? data.frame_cloud : data.cloud;
  const int num_points = static_cast<int>(own.size());
  const bool distorted = frame.color_intrinsics.HasDistortion();
  constexpr int kPointChunk = 1 << 15;
  const int point_chunks = (num_points + kPointChunk - 1) / kPointChunk;
  std::vector<int32_t> point_pixel(num_points);
  segmentation::ParallelFor(1 + point_chunks, o.num_threads, [&](int task) {
    if (task == 0) {
      ranking =
          RankRegionlets(*regs, *scores, data.image_size, RankingOptionsOf(o));
      return;
    }
    const int begin = (task - 1) * kPointChunk,
              end = std::min(num_points, begin + kPointChunk);
    for (int i = begin; i < end; ++i) {
      point_pixel[i] = -1;
      const Eigen::Vector2f uv =
          subsampled ? geometry::ProjectPoint(own.points[i],
                                              frame.color_intrinsics, distorted)
                     : data.pixels[i];
      if (!std::isfinite(uv.x())) continue;
      const int x = static_cast<int>(std::lround(uv.x())),
                y = static_cast<int>(std::lround(uv.y()));
      if (x < 0 || y < 0 || x >= width || y >= height) continue;
      const int owner = data.owner.at<int32_t>(y, x);
      if (owner < 0) continue;
      const float z = own.points[i].z(), zo = data.cloud.points[owner].z();
      if (z - zo <= o.visibility_relative_jump * z)
        point_pixel[i] = y * width + x;
    }
  });
  if (!ranking.ok()) return ranking.status();
  DISCERN_RETURN_IF_ERROR(CheckCancel("ranking"));
  const std::vector<int>& order = ranking->order;
  const std::vector<int32_t>& owner_rank = ranking->owner;
  const std::vector<int>& owned = ranking->owned_pixels;
  // Output: the structures (each one task: features, box, mask), the scene
  // labels and the point labels (chunks of pixels and of points), all on every
  // thread; out_index first, since the labels name structures by it.
  std::vector<int> out_index(n, -1), out_rank;
  const int top = o.max_structures == 0 ? n : std::min(n, o.max_structures);
  for (int rank = 0; rank < n; ++rank) {
    if (rank >= top && owned[rank] == 0) continue;
    out_index[rank] = static_cast<int>(out_rank.size());
    out_rank.push_back(rank);
  }
  const int num_structures = static_cast<int>(out_rank.size());
  result.structures.resize(num_structures);
  result.scene_labels = cv::Mat(height, width, CV_32SC1);
  result.point_labels.resize(num_points);
  int32_t* labels = result.scene_labels.ptr<int32_t>(0);
  const int num_pixels = width * height;
  constexpr int kLabelChunk = 1 << 16;
  const int pixel_chunks = (num_pixels + kLabelChunk - 1) / kLabelChunk;
  const int label_chunks = (num_points + kLabelChunk - 1) / kLabelChunk;
  auto label_of_pixel = [&](int p) {
    return owner_rank[p] < 0 ? -1 : out_index[owner_rank[p]];
  };
  segmentation::ParallelFor(
      num_structures + pixel_chunks + label_chunks, o.num_threads,
      [&](int task) {
        if (task >= num_structures + pixel_chunks) {
          const int begin =
                        (task - num_structures - pixel_chunks) * kLabelChunk,
                    end = std::min(num_points, begin + kLabelChunk);
          for (int i = begin; i < end; ++i) {
            result.point_labels[i] =
                point_pixel[i] < 0 ? -1 : label_of_pixel(point_pixel[i]);
          }
          return;
        }
        if (task >= num_structures) {
          const int begin = (task - num_structures) * kLabelChunk,
                    end = std::min(num_pixels, begin + kLabelChunk);
          for (int p = begin; p < end; ++p) labels[p] = label_of_pixel(p);
          return;
        }
        const int rank = out_rank[task];
        const int id = order[rank];
        const regionlets::Regionlet& r = (*regs)[id];
        const scoring::RegionletScore& sc = (*scores)[id];
        Structure& s = result.structures[task];
        s.rank = task;
        s.score = sc.log_score;
        s.modality = r.modality;
        s.threshold_k = r.threshold_k;
        s.features = sc.features;
        s.features.reserve(s.features.size() + 9);
        s.features.push_back(
            {"merged_hypotheses", static_cast<double>(r.merged_count)});
        s.features.push_back(
            {"scene_pixels", static_cast<double>(owned[rank])});
        // Why it ranked where it did: its place in the plain score order, and
        // whether (and by which overlap) diversification demoted it.
        s.features.push_back(
            {"score_position",
             static_cast<double>(ranking->score_position[id])});
        s.features.push_back(
            {"demoted", static_cast<double>(ranking->demoted[id])});
        s.features.push_back(
            {"demoted_by_rank",
             static_cast<double>(ranking->demoted_by_rank[id])});
        s.features.push_back({"demoted_by_iou", ranking->demoted_by_iou[id]});
        s.features.push_back(
            {"covered_fraction", ranking->covered_fraction[id]});
        if (data.has_range)
          s.features.push_back({"plane_rms_m", sc.plane_rms_m});
        s.box = r.box;
        s.mask = cv::Mat::zeros(r.box.height(), r.box.width(), CV_8UC1);
        // One division per run of pixels in one row, not per pixel.
        int row_begin = 0, row_end = 0;
        uint8_t* row = nullptr;
        int row_offset = 0;  // the linear pixel of the row's mask column 0
        for (int32_t p : r.pixels) {
          if (p >= row_end || p < row_begin) {
            const int y = p / width;
            row_begin = y * width;
            row_end = row_begin + width;
            row = s.mask.ptr<uint8_t>(y - r.box.y_min);
            row_offset = row_begin + r.box.x_min;
          }
          row[p - row_offset] = 255;
        }
        s.pixel_count = static_cast<int>(r.pixels.size());
        s.point_count = static_cast<int>(r.points.size());
        s.centroid = sc.centroid;
        s.box3d = sc.box3d;
      });
  stage("ranking", MsSince(t0));
  stage("total", MsSince(t_total));
  return result;
}

}  // namespace discern::structure
