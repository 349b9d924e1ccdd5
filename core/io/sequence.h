// File: core/io/sequence.h
//
// Recorded RGB-D sequences on disk, read frame by frame, and the TUM RGB-D
// layout written back.
//
// Layouts (detected from the folder, or forced with
// SequenceReaderOptions::layout):
//   kTum            rgb.txt + depth.txt ("timestamp path" lines, '#' comments;
//   associations.txt alone also
//                   works), colour PNG + 16-bit depth PNG at 5000 per metre.
//                   Colour and depth are paired by nearest timestamp, greedily
//                   and one-to-one, within max_time_difference_s (TUM's
//                   associate.py). Optional groundtruth.txt (t tx ty tz qx qy
//                   qz qw) gives poses.
//   kPclGrabberPcd  PCL's grabber recording:
//   pcd/frame_<YYYYMMDDTHHMMSS.ffffff>.pcd organized coloured clouds
//   kPclGrabberTiff ... or tiff/frame_<stamp>_rgb.tiff +
//   frame_<stamp>_depth.tiff (16-bit, millimetres), with
//                   the intrinsics XML (camera_intrinsics_*.xml) beside pcd/
//                   and tiff/; timestamps from names.
//   kPcdFiles       a folder of .pcd files or a glob ("dir/*.pcd"), natural
//   name order; each a coloured cloud,
//                   organized or not, read as ReadPcdFrame reads it: an
//                   unorganized cloud is seen through the sequence's
//                   intrinsics when given (options or a file), else through
//                   the 640x480 virtual camera that sees all its points.
//   kColorDepthPose color/N.png + depth/N.pgm (16-bit, millimetres) + pose.txt
//   (one "tx ty tz qx qy qz qw"
//                   line per frame, camera to world), N numeric.
//   kMcap           a ROS 2 (or ROS 1) MCAP file, or a rosbag2 folder whose
//                   metadata.yaml names mcap storage; see "Robot recordings".
//   kRosbag2Sqlite  a rosbag2 sqlite3 .db3 file, or a rosbag2 folder holding
//                   one (metadata.yaml names sqlite3 storage).
//   kRos1Bag        a ROS 1 .bag file (format 2.0).
//
// Robot recordings (kMcap, kRosbag2Sqlite, kRos1Bag; recording.h reads the
// storage, ros_messages.h the messages). Topics, unless named in the options:
//   colour  a sensor_msgs/Image or CompressedImage topic whose name holds
//           none of "depth", "infra", "ir", "disparity", "confidence",
//           "mask": names holding "color", "colour" or "rgb" first, then
//           Image before CompressedImage, then by name;
//   depth   a sensor_msgs/Image or CompressedImage ".../compressedDepth" topic
//           whose name holds "depth": names holding "aligned" or "registered"
//           (depth already in the colour camera) first, then Image before
//           CompressedImage, then by name;
//   cloud   the first sensor_msgs/PointCloud2 topic by name, used only when
//           there is no depth topic;
//   camera  sensor_msgs/CameraInfo "camera_info" beside each image topic (the
//   info    image topic's namespace: /cam/color/image_raw[/compressed] ->
//           /cam/color/camera_info); its first message gives the intrinsics.
// Colour and depth (or cloud) messages are paired one to one by header stamp,
// closest first, within max_time_difference_s (the TUM pairing); a stamp of 0
// is replaced by the recording's log time. The depth-to-colour transform
// (range_to_color) comes from tf2_msgs/TFMessage on /tf_static, chained
// through the tree from the depth frame to the colour frame; identity when the
// frames are the same (aligned depth) or no transform joins them (a warning).
// Depth units: 16UC1 in millimetres (1000 per metre), 32FC1 in metres.
// A recording cut short plays up to the cut (see warnings()).
// Intrinsics, in order of precedence: options.intrinsics;
// options.intrinsics_path; a file in the folder (intrinsics.{json,yaml,yml,xml}
// for kTum / kColorDepthPose / kPcdFiles, the grabber XML for the PCL layouts);
// else KinectIntrinsics(). Frames are registered (range_to_color = identity);
// depth_intrinsics.json in a TUM folder gives the depth camera its own
// intrinsics. Timestamps are nanoseconds; layouts without them
// (kColorDepthPose, plain PCD names) get i / nominal_frame_rate_hz.
//
//   DISCERN_ASSIGN_OR_RETURN(std::unique_ptr<SequenceReader> seq,
//   SequenceReader::Create(dir)); for (size_t i = 0; i < seq->size(); ++i) {
//   DISCERN_ASSIGN_OR_RETURN(RgbdFrame f, seq->Read(i)); ... }

#ifndef DISCERN_CORE_IO_SEQUENCE_H_
#define DISCERN_CORE_IO_SEQUENCE_H_

#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "Eigen/Geometry"
#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "core/common/camera_intrinsics.h"
#include "core/common/rgbd_frame.h"

namespace discern::io {

struct BagTopics;   // bag_sequence.cc
struct BagScanner;  // bag_sequence.cc

enum class SequenceLayout {
  kAuto,
  kTum,
  kPclGrabberPcd,
  kPclGrabberTiff,
  kPcdFiles,
  kColorDepthPose,
  kMcap,
  kRosbag2Sqlite,
  kRos1Bag
};

// "tum", "pcl_grabber_pcd", ... (for messages and logs).
const char* SequenceLayoutName(SequenceLayout layout);

// Robot recordings: topics to use instead of the automatic choice (empty =
// automatic; see the file comment).
struct RecordingTopics {
  std::string color_topic;
  std::string depth_topic;
  std::string cloud_topic;  // instead of depth
  std::string color_info_topic;
  std::string depth_info_topic;
};

struct SequenceReaderOptions {
  SequenceLayout layout = SequenceLayout::kAuto;  // kAuto: detect; a PCL
                                                  // grabber folder prefers pcd/
  double max_time_difference_s =
      0.02;  // TUM colour-depth association window, > 0
  double depth_units_per_metre =
      0.0;  // 0: the layout's own (TUM 5000, grabber XML factor, mm 1000)
  std::optional<CameraIntrinsics> intrinsics;  // overrides every file
  std::string intrinsics_path;  // an intrinsics file (see intrinsics_io.h)
  double nominal_frame_rate_hz =
      30.0;  // timestamps for layouts that store none, > 0
  // The part of the sequence to read, in seconds from its first frame's
  // timestamp: frames at [start_s, start_s + duration_s). Both >= 0;
  // duration_s 0 = to the end.
  double start_s = 0.0;
  double duration_s = 0.0;
  RecordingTopics topics;
};

// OK, or kInvalidArgument naming the field.
absl::Status Validate(const SequenceReaderOptions& options);

class SequenceReader {
 public:
  // Scans `path` (a folder, a glob of PCD files, one PCD file, an MCAP file or
  // a rosbag2 folder or .db3 file) and lists its frames; frames are read
  // lazily by Read(). Errors: kNotFound for a missing path; kInvalidArgument
  // for an unknown layout, a malformed list / pose / calibration file, a forced
  // layout that does not fit, invalid options, or a recording without a usable
  // colour topic (the message lists its topics and types); kOutOfRange for a
  // start_s past the end.
  static absl::StatusOr<std::unique_ptr<SequenceReader>> Create(
      const std::string& path, const SequenceReaderOptions& options = {});

  size_t size() const { return entries_.size(); }
  SequenceLayout layout() const { return layout_; }
  int64_t timestamp_ns(size_t i) const { return entries_.at(i).timestamp_ns; }
  const std::string& frame_id(size_t i) const {
    return entries_.at(i).frame_id;
  }
  bool has_poses() const { return has_poses_; }
  // What was read with a problem that did not stop the sequence (a recording
  // cut short, a skipped chunk, a missing transform), and for robot
  // recordings which topics were chosen; for the user to see.
  const std::vector<std::string>& warnings() const { return warnings_; }
  const std::vector<std::string>& notes() const { return notes_; }

  // Frame i (0-based): colour RGB8, range as a depth image in metres (kTum,
  // kPclGrabberTiff, kColorDepthPose) or organized points (kPclGrabberPcd,
  // kPcdFiles; an unorganized cloud is put on a camera's grid first). Errors:
  // kOutOfRange for i >= size(), the reader errors of the frame's files, and
  // frames that fail Validate(RgbdFrame) (e.g. intrinsics of another size than
  // the images).
  absl::StatusOr<RgbdFrame> Read(size_t i) const;

  // Camera-to-world pose of frame i (kColorDepthPose pose.txt; kTum
  // groundtruth.txt within max_time_difference_s). kNotFound when the sequence
  // or the frame has none.
  absl::StatusOr<Eigen::Isometry3d> Pose(size_t i) const;

 private:
  struct Entry {
    std::string color_path;
    std::string depth_path;
    std::string pcd_path;
    int64_t timestamp_ns = 0;
    std::string frame_id;
    std::optional<Eigen::Isometry3d> pose;
    // Robot recordings: the messages of the frame (indexes into the
    // recording's messages(), -1 = none).
    int64_t color_message = -1;
    int64_t depth_message = -1;
    int64_t cloud_message = -1;
  };
  SequenceReader() = default;

  SequenceLayout layout_ = SequenceLayout::kAuto;
  std::vector<Entry> entries_;
  double depth_units_per_metre_ = 1000.0;
  // Intrinsics of colour and depth; a size of 0 means "the size of the frame's
  // image".
  std::optional<CameraIntrinsics> color_intrinsics_;
  std::optional<CameraIntrinsics> depth_intrinsics_;
  // Whether color_intrinsics_ came from the options or a file (not the Kinect
  // default): unorganized clouds of kPcdFiles are then seen through them.
  bool intrinsics_given_ = false;
  bool has_poses_ = false;
  std::vector<std::string> warnings_;
  std::vector<std::string> notes_;
  // Robot recordings: the recording and how its topics map to frames.
  std::shared_ptr<const BagTopics> bag_;

  absl::StatusOr<RgbdFrame> ReadBagFrame(const Entry& e) const;

  friend class SequenceScanner;
  friend struct BagScanner;
};

// Writes `frames` in the TUM layout: rgb/<name>.png (8-bit RGB),
// depth/<name>.png (16-bit, 5000 per metre), rgb.txt, depth.txt,
// associations.txt and intrinsics.json (colour; depth_intrinsics.json too when
// the depth camera differs). <name> is the frame id when it is a plain file
// name ([A-Za-z0-9_.-], unique), else the timestamp in seconds. Frames need
// depth (kDepthImage, or organized points with range_intrinsics of their grid),
// range_to_color = identity and strictly increasing timestamps >= 0. Mono
// colour is written as RGB. SequenceReader::Create(dir) gives the frames back
// (depth within 0.1 mm, the quantisation).
absl::Status WriteTumSequence(const std::string& dir,
                              const std::vector<RgbdFrame>& frames);

}  // namespace discern::io

#endif  // DISCERN_CORE_IO_SEQUENCE_H_
