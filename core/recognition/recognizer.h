// File: core/recognition/recognizer.h
//
// Keypoint object recognition (the second paper's Section 4, after Lowe 2004):
// SIFT features of the colour image (restricted to candidate regions or the
// whole image) are matched against every registered model with a FLANN kd-tree
// and Lowe's ratio test, grouped by pose with a Hough transform over position,
// orientation and log-scale, and each cluster is verified by RANSAC
// (homography, affine fallback). Several objects and several instances of one
// object are found per frame.
//
//   DISCERN_ASSIGN_OR_RETURN(std::unique_ptr<Recognizer> recognizer,
//   Recognizer::Create());
//   DISCERN_RETURN_IF_ERROR(recognizer->AddModel(model));          // model.id
//   != 0 (from the model store) DISCERN_ASSIGN_OR_RETURN(std::vector<Detection>
//   found, recognizer->Recognize(frame, {}));
//
// Thread safety: Recognize may run concurrently from many threads and
// concurrently with AddModel/RemoveModel; it works on a snapshot of the index
// taken when it starts. Writers are serialized among themselves.

#ifndef DISCERN_CORE_RECOGNITION_RECOGNIZER_H_
#define DISCERN_CORE_RECOGNITION_RECOGNIZER_H_

#include <cstdint>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include "absl/base/thread_annotations.h"
#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "absl/synchronization/mutex.h"
#include "core/common/option_info.h"
#include "core/common/rgbd_frame.h"
#include "core/common/scene.h"
#include "core/recognition/object_model.h"
#include "core/recognition/pose_estimation.h"
#include "core/recognition/sift_features.h"

namespace discern::recognition {

struct RecognizeOptions {
  // The frame's SIFT settings. sift.double_image = true allows Lowe's
  // doubling before the first octave (as for the models); where it applies is
  // chosen by double_max_region_px. false never doubles (the fast mode).
  SiftOptions sift;
  // A search area (each small candidate region's crop, or the whole image when
  // no regions are given) is doubled when its larger side, after dilation, is
  // at most this many pixels; larger regions are searched undoubled together.
  // Doubling buys the finest keypoints, which small objects need (mOSD objects
  // registered from their segments, their regions given: 84.8 % located with
  // this default, as with everything doubled, 57.1 % with nothing doubled)
  // and costs 4x the pixels; large areas have keypoints enough at the original
  // resolution. The whole 640x480 image is not doubled by default; 100000
  // doubles everything (Lowe's, ~5x slower on a whole frame).
  // Range: [0, 100000].
  int double_max_region_px = 240;
  // The doubled crops (margins included) together cover at most this fraction
  // of the frame's pixels; small regions beyond it, in their given order (the
  // pipeline gives them best-ranked first), are searched undoubled. Bounds the
  // cost when a segmentation returns many small structures (each doubled crop
  // costs 4x its pixels). Range: [0, 16].
  double max_doubled_area_fraction = 0.6;
  // SIFT runs on several search areas at once (std::thread, ParallelFor of
  // core/common/parallel.h, cv::getNumThreads() threads).
  bool parallel_areas = true;
  // Lowe's ratio test: a match is kept when d1 < ratio * d2 (d2 = nearest
  // neighbour from another model, or the farthest of the k retrieved when all
  // come from the same model). Range: (0, 1].
  double ratio_threshold = 0.8;
  // Leaves visited per kd-tree search. Range: [1, 10000].
  int flann_checks = 64;
  // Neighbours retrieved per descriptor. Range: [2, 16].
  int knn = 2;
  // Candidate regions (when given to Recognize): each structure's mask (or
  // box) is dilated by this radius. Range: [0, 200].
  int region_dilation_px = 8;
  // false = the whole image even when regions are given.
  bool use_candidate_regions = true;
  // Hough pose clustering (Lowe 2004, Section 7.3): bin widths; each match
  // votes for the two nearest bins in every dimension (16 bins).
  double orientation_bin_deg = 30.0;  // Range: [1, 180].
  double scale_bin_factor = 2.0;      // Range: (1, 8].
  // Position bin width as a fraction of the model's largest dimension at the
  // bin's scale. Range: (0, 2].
  double position_bin_fraction = 0.25;
  int min_cluster_votes = 3;  // Range: [3, 1000].
  // RANSAC verification: inlier distance in the frame, pixels. Range: (0, 100].
  double ransac_reprojection_px = 5.0;
  int ransac_iterations = 2000;  // Range: [10, 100000].
  int min_inliers = 10;          // Range: [4, 10000].
  // The model may appear 1/x to x times its training size. Range: [1, 100].
  double max_scale_change = 8.0;
  // Confidence = n / (n + confidence_half_inliers) for n inliers (0.5 at
  // n = confidence_half_inliers). Range: (0, 10000].
  double confidence_half_inliers = 20.0;
  // Detections below are dropped. Range: [0, 1].
  double min_confidence = 0.0;
  int max_detections = 50;          // Range: [1, 1000].
  int max_instances_per_model = 8;  // Range: [1, 100].
  // The 3D centroid and extent need this many range points in the quad.
  // Range: [1, 1000000].
  int min_depth_points = 10;
  // A 6-DoF pose per detection where the model view has 3D points at enough
  // inliers, or else the frame has range data there (docs/recognition.md,
  // "Pose"); false skips it.
  bool estimate_pose = true;
  PoseOptions pose;
};

// OK, or kInvalidArgument naming the first field out of range.
absl::Status Validate(const RecognizeOptions& options);

// Sets the field called `name` (the field names above; SIFT fields as
// "sift.contrast_threshold", ...; booleans take 0 or 1, integers must be
// whole). kInvalidArgument for an unknown name, a non-integer value for an
// integer field or a value out of the field's range.
absl::Status SetRecognizeOption(RecognizeOptions& options,
                                std::string_view name, double value);

// Every name SetRecognizeOption accepts, with its default, range (OptionInfo's
// min_exclusive marks the (min, max] ranges), integer flag and doc.
std::vector<OptionInfo> ListRecognizeOptions();

struct RecognizerOptions {
  int kdtree_count =
      4;  // randomized kd-trees per index segment. Range: [1, 16].
};

absl::Status Validate(const RecognizerOptions& options);

class Recognizer {
 public:
  static absl::StatusOr<std::unique_ptr<Recognizer>> Create(
      const RecognizerOptions& options = {});
  ~Recognizer();

  Recognizer(const Recognizer&) = delete;
  Recognizer& operator=(const Recognizer&) = delete;

  // Adds a model to the index (a new kd-tree segment of its descriptors; small
  // segments are merged in the Bentley-Saxe manner, so the index is never
  // rebuilt whole per call). kInvalidArgument for an invalid model or id 0,
  // kAlreadyExists for an id already present.
  absl::Status AddModel(const ObjectModel& model);

  // Adds several models as one segment (start-up from the model store: one
  // kd-forest build instead of one per model). All or nothing; errors as
  // AddModel, the message naming models[i].
  absl::Status AddModels(const std::vector<ObjectModel>& models);

  // Removes a model (the segment holding it is rebuilt without it). kNotFound
  // for an unknown id.
  absl::Status RemoveModel(int64_t model_id);

  // Changes the label reported for a model. kNotFound for an unknown id,
  // kInvalidArgument for an empty label.
  absl::Status RenameModel(int64_t model_id, const std::string& label);

  std::vector<int64_t> ModelIds() const;
  int ModelCount() const;
  int DescriptorCount() const;
  int SegmentCount() const;  // kd-tree segments in the index

  // Detections by decreasing confidence. With `candidate_regions` (and
  // use_candidate_regions), SIFT runs only inside the regions' dilated masks;
  // Detection::structure is the index of the region whose mask overlaps the
  // detection's quad the most (-1 when none does, or without regions). 3D
  // centroid and extent come from the frame's range points that project inside
  // the quad; the pose from the inliers (RecognizeOptions::estimate_pose). An
  // index without models gives no detections. kInvalidArgument for an invalid
  // frame or options, or a region whose mask disagrees with its box.
  absl::StatusOr<std::vector<Detection>> Recognize(
      const RgbdFrame& frame, const RecognizeOptions& options = {},
      const std::vector<Structure>* candidate_regions = nullptr) const;

  struct State;  // the immutable index snapshot (defined in the .cc)

 private:
  explicit Recognizer(const RecognizerOptions& options);

  const RecognizerOptions options_;
  absl::Mutex write_mu_;  // serializes AddModel / RemoveModel / RenameModel
  mutable absl::Mutex mu_;
  std::shared_ptr<const State> state_ ABSL_GUARDED_BY(mu_);
};

}  // namespace discern::recognition

#endif  // DISCERN_CORE_RECOGNITION_RECOGNIZER_H_
