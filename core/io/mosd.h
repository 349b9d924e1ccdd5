// File: core/io/mosd.h
//
// The Modified Object Segmentation Database (mOSD, Richtsfeld et al. 2012,
// relabelled by S. Alexandrov): 640x480 PCD files (organized, a few not) with a
// per-point ground-truth "label" field. Label 0 = no depth or cropped, 1..9 =
// parts of the supporting table, 20..29 = parts of the first object, 30..39 =
// the second, and so on. The colour image comes back whole from the cloud
// (cropped points keep their colour); intrinsics are fx = fy = 525, c = (319.5,
// 239.5).
//
//   DISCERN_ASSIGN_OR_RETURN(MosdScene scene, io::ReadMosdScene(dir +
//   "/learn0.pcd"));
//   // scene.object_labels: 0 none, 1 table, 2..num_objects+1 objects

#ifndef DISCERN_CORE_IO_MOSD_H_
#define DISCERN_CORE_IO_MOSD_H_

#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "core/common/rgbd_frame.h"
#include "opencv2/core.hpp"

namespace discern::io {

inline constexpr int kMosdNoLabel = 0;
inline constexpr int kMosdTableLabel = 1;
inline constexpr int kMosdFirstObjectLabel = 2;

struct MosdScene {
  RgbdFrame frame;  // registered Kinect frame: RGB8 colour + organized points
                    // (kPoints)
  cv::Mat part_labels;    // CV_32SC1, the file's raw per-point labels
  cv::Mat object_labels;  // CV_32SC1: 0 = no label, 1 = table (raw 1..9), k >=
                          // 2 = object (raw / 10)
  int num_objects =
      0;  // objects are labelled 2..num_objects+1 in object_labels
  std::string category;  // "boxes", "stacked_boxes", "occluded", "cylindrical"
                         // (learn), also "mixed", "complex" (test); empty when
                         // the file name is not learnN / testN
  int index = -1;        // N of learnN.pcd / testN.pcd, -1 otherwise
};

// Reads one mOSD scene. An unorganized scene (a grid's valid points only, as
// three of the database's scenes are) is projected through the Kinect's
// intrinsics into its 640x480 grid (FrameFromUnorganizedCloud): pixels no
// point falls on have no depth, no colour (black) and label 0. Errors: those
// of ReadPcd; a cloud without colours or without a "label" field; a negative
// label.
absl::StatusOr<MosdScene> ReadMosdScene(const std::string& path);

// The object label of a raw part label (the mapping above).
int MosdObjectLabel(int part_label);

// The category of learn scene `index` (0-16 boxes, 17-24 stacked_boxes, 25-32
// occluded, 33-44 cylindrical), or empty outside 0..44. With test = true, the
// test-set ranges (0-15, 16-23, 24-30, 31-42, 43-54 mixed, 55-65 complex).
std::string MosdCategory(int index, bool test = false);

// The learnN.pcd / testN.pcd files of `dir`, sorted by N (learn before test);
// empty when there are none or the folder does not exist.
std::vector<std::string> ListMosdScenes(const std::string& dir);

}  // namespace discern::io

#endif  // DISCERN_CORE_IO_MOSD_H_
