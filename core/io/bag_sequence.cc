// File: core/io/bag_sequence.cc
//
// Robot recordings as SequenceReader frames (see "Robot recordings" in
// sequence.h): the topic choice, colour-depth pairing by header stamp, the
// intrinsics from CameraInfo, the depth-to-colour transform from /tf_static,
// and the decoding of one frame's messages.

#include <algorithm>
#include <cmath>
#include <cstring>
#include <functional>
#include <map>
#include <optional>

#include "absl/strings/ascii.h"
#include "absl/strings/match.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "absl/strings/str_join.h"
#include "absl/strings/strip.h"
#include "core/common/status_macros.h"
#include "core/io/image_io.h"
#include "core/io/internal/associate.h"
#include "core/io/internal/bag_scanner.h"
#include "core/io/pcd_io.h"
#include "core/io/recording.h"
#include "core/io/ros_messages.h"
#include "core/io/yaml_text.h"
#include "yaml-cpp/yaml.h"

namespace discern::io {

namespace fs = std::filesystem;

namespace {

constexpr char kImage[] = "sensor_msgs/Image";
constexpr char kCompressedImage[] = "sensor_msgs/CompressedImage";
constexpr char kCameraInfo[] = "sensor_msgs/CameraInfo";
constexpr char kPointCloud2[] = "sensor_msgs/PointCloud2";
constexpr char kTfMessage[] = "tf2_msgs/TFMessage";
const std::vector<std::string> kImageTypes = {kImage, kCompressedImage};
const std::vector<std::string> kCloudTypes = {kPointCloud2};

}  // namespace

struct BagTopics {
  std::shared_ptr<const Recording> recording;
  int color = -1;  // topic indexes, -1 = none
  int depth = -1;
  int cloud = -1;
  Eigen::Isometry3d range_to_color = Eigen::Isometry3d::Identity();
  double depth_units_per_metre = kMillimetreDepthUnitsPerMetre;
};

namespace {

bool Decodable(const RecordingTopic& t) {
  return t.encoding != MessageEncoding::kOther && t.message_count > 0;
}

bool NameHasAny(const std::string& name,
                std::initializer_list<const char*> words) {
  const std::string lower = absl::AsciiStrToLower(name);
  for (const char* w : words) {
    if (absl::StrContains(lower, w)) return true;
  }
  return false;
}

// "ir" as a whole path or word part ("/ir/", "_ir", "ir_"), not inside
// "mirror".
bool NameHasIr(const std::string& name) {
  const std::string lower = absl::AsciiStrToLower(name);
  for (size_t at = lower.find("ir"); at != std::string::npos;
       at = lower.find("ir", at + 1)) {
    const bool start = at == 0 || !absl::ascii_isalpha(lower[at - 1]);
    const bool end =
        at + 2 >= lower.size() || !absl::ascii_isalpha(lower[at + 2]);
    if (start && end) return true;
  }
  return false;
}

// The best-ranked topic index among `candidates` (lower rank first, then by
// name), -1 for none.
int Best(const std::vector<RecordingTopic>& topics,
         const std::vector<std::pair<int, int>>& ranked) {
  int best = -1, best_rank = 0;
  for (const auto& [index, rank] : ranked) {
    if (best < 0 || rank < best_rank ||
        (rank == best_rank && topics[index].name < topics[best].name)) {
      best = index;
      best_rank = rank;
    }
  }
  return best;
}

int FindTopic(const std::vector<RecordingTopic>& topics,
              const std::string& name) {
  for (size_t i = 0; i < topics.size(); ++i) {
    if (topics[i].name == name) return static_cast<int>(i);
  }
  return -1;
}

// The camera_info topic beside an image topic.
std::string InfoTopicFor(std::string image_topic) {
  for (const char* suffix : {"/compressedDepth", "/compressed"}) {
    if (absl::EndsWith(image_topic, suffix))
      image_topic.resize(image_topic.size() - std::strlen(suffix));
  }
  const size_t slash = image_topic.rfind('/');
  return (slash == std::string::npos ? std::string()
                                     : image_topic.substr(0, slash)) +
         "/camera_info";
}

struct StampedMessage {
  int64_t stamp_ns = 0;
  int64_t message = 0;  // index into messages()
  std::string frame_id;
};

// Finds the parent chain of `frame` in the static tree: root frame and
// root_from_frame.
std::pair<std::string, Eigen::Isometry3d> RootOf(
    const std::map<std::string, std::pair<std::string, Eigen::Isometry3d>>&
        parent_of,
    std::string frame) {
  Eigen::Isometry3d root_from = Eigen::Isometry3d::Identity();
  for (int depth = 0; depth < 256; ++depth) {
    auto it = parent_of.find(frame);
    if (it == parent_of.end()) break;
    root_from = it->second.second * root_from;
    frame = it->second.first;
  }
  return {frame, root_from};
}

std::string StripSlash(std::string s) {
  return std::string(absl::StripPrefix(s, "/"));
}

}  // namespace

class BagScanner::Scanner {
 public:
  Scanner(const SequenceReaderOptions& options, SequenceReader* reader,
          std::vector<std::string>* warnings, std::vector<std::string>* notes)
      : options_(options),
        reader_(reader),
        warnings_(warnings),
        notes_(notes) {}

  absl::StatusOr<std::shared_ptr<BagTopics>> Run(
      std::shared_ptr<const Recording> recording) {
    auto bag = std::make_shared<BagTopics>();
    bag->recording = recording;
    rec_ = recording.get();
    const std::vector<RecordingTopic>& topics = rec_->topics();
    for (const std::string& w : rec_->warnings()) warnings_->push_back(w);

    const auto color_rank = [&](int i) -> std::optional<int> {
      const RecordingTopic& t = topics[i];
      if (NameHasAny(t.name,
                     {"depth", "infra", "disparity", "confidence", "mask"}) ||
          NameHasIr(t.name))
        return std::nullopt;
      const int named = NameHasAny(t.name, {"color", "colour", "rgb"}) ? 0 : 2;
      return named + (t.type == kImage ? 0 : 1);
    };
    const auto depth_rank = [&](int i) -> std::optional<int> {
      const RecordingTopic& t = topics[i];
      if (!NameHasAny(t.name, {"depth"})) return std::nullopt;
      if (t.type == kCompressedImage &&
          !absl::EndsWith(t.name, "compressedDepth"))
        return std::nullopt;
      const int aligned = NameHasAny(t.name, {"aligned", "registered"}) ? 0 : 2;
      return aligned + (t.type == kImage ? 0 : 1);
    };
    const auto any_rank = [](int) -> std::optional<int> { return 0; };
    DISCERN_ASSIGN_OR_RETURN(
        bag->color,
        Choose(options_.topics.color_topic, "colour", kImageTypes, color_rank));
    DISCERN_ASSIGN_OR_RETURN(
        bag->depth,
        Choose(options_.topics.depth_topic, "depth", kImageTypes, depth_rank));
    if (bag->depth < 0 || !options_.topics.cloud_topic.empty()) {
      DISCERN_ASSIGN_OR_RETURN(
          bag->cloud,
          Choose(options_.topics.cloud_topic, "cloud", kCloudTypes, any_rank));
      if (!options_.topics.cloud_topic.empty()) bag->depth = -1;
    }
    if (bag->color < 0 && bag->cloud < 0) {
      return absl::InvalidArgumentError(
          absl::StrCat(rec_->path(), ": no colour image topic (", kImage,
                       " or ", kCompressedImage,
                       " in CDR or ROS 1, with messages) nor a ", kPointCloud2,
                       " topic; name one with --color-topic / --cloud-topic. "
                       "The recording has:\n",
                       rec_->DescribeTopics()));
    }
    for (const auto& [label, index] :
         std::vector<std::pair<const char*, int>>{{"colour", bag->color},
                                                  {"depth", bag->depth},
                                                  {"cloud", bag->cloud}}) {
      if (index >= 0)
        notes_->push_back(absl::StrCat(
            label, ": ", topics[index].name, " (", topics[index].type, ", ",
            topics[index].message_count, " messages)"));
    }
    if (bag->color >= 0 && bag->depth < 0 && bag->cloud < 0)
      warnings_->push_back(absl::StrCat(
          rec_->path(),
          ": no depth or cloud topic: the frames carry colour only"));
    bag->depth_units_per_metre = options_.depth_units_per_metre > 0.0
                                     ? options_.depth_units_per_metre
                                     : kMillimetreDepthUnitsPerMetre;
    reader_->depth_units_per_metre_ = bag->depth_units_per_metre;

    // Intrinsics.
    const int image = bag->color >= 0 ? bag->color : bag->cloud;
    DISCERN_ASSIGN_OR_RETURN(
        std::optional<CameraIntrinsics> color_k,
        Intrinsics(options_.topics.color_info_topic, image, "colour"));
    if (color_k.has_value()) reader_->color_intrinsics_ = color_k;
    if (bag->depth >= 0) {
      DISCERN_ASSIGN_OR_RETURN(
          std::optional<CameraIntrinsics> depth_k,
          Intrinsics(options_.topics.depth_info_topic, bag->depth, "depth"));
      if (depth_k.has_value()) reader_->depth_intrinsics_ = depth_k;
    }

    // Stamps and pairing.
    std::vector<StampedMessage> color, range;
    const int range_topic = bag->depth >= 0 ? bag->depth : bag->cloud;
    DISCERN_RETURN_IF_ERROR(Stamps(bag->color, range_topic, &color, &range));
    const int64_t max_ns = static_cast<int64_t>(
        std::llround(options_.max_time_difference_s * 1e9));
    auto entry = [&](const StampedMessage& m) {
      SequenceReader::Entry e;
      e.timestamp_ns = m.stamp_ns;
      e.frame_id =
          absl::StrCat(m.stamp_ns / 1000000000, ".",
                       absl::StrFormat("%09d", m.stamp_ns % 1000000000));
      return e;
    };
    if (bag->color >= 0 && range_topic >= 0) {
      std::vector<internal::Stamped> a(color.size()), b(range.size());
      for (size_t i = 0; i < color.size(); ++i) a[i].ns = color[i].stamp_ns;
      for (size_t i = 0; i < range.size(); ++i) b[i].ns = range[i].stamp_ns;
      const std::vector<std::pair<size_t, size_t>> pairs =
          internal::Associate(a, b, max_ns);
      for (const auto& [i, j] : pairs) {
        SequenceReader::Entry e = entry(color[i]);
        e.color_message = color[i].message;
        (bag->depth >= 0 ? e.depth_message : e.cloud_message) =
            range[j].message;
        reader_->entries_.push_back(std::move(e));
      }
      if (pairs.size() < color.size()) {
        notes_->push_back(absl::StrFormat(
            "%d of %d colour images paired with a %s message within %.3f s "
            "(the others have none that close)",
            pairs.size(), color.size(), bag->depth >= 0 ? "depth" : "cloud",
            options_.max_time_difference_s));
      }
      if (pairs.empty()) {
        return absl::InvalidArgumentError(absl::StrFormat(
            "%s: no colour image of %s has a %s message within %.3f s "
            "(max_time_difference_s); the first "
            "stamps are %.6f s and %.6f s",
            rec_->path(), topics[bag->color].name, topics[range_topic].name,
            options_.max_time_difference_s, color.front().stamp_ns / 1e9,
            range.front().stamp_ns / 1e9));
      }
      DISCERN_ASSIGN_OR_RETURN(
          bag->range_to_color,
          RangeToColor(range.front().frame_id, color.front().frame_id));
    } else if (bag->color >= 0) {
      for (const StampedMessage& m : color) {
        SequenceReader::Entry e = entry(m);
        e.color_message = m.message;
        reader_->entries_.push_back(std::move(e));
      }
    } else {
      for (const StampedMessage& m : range) {
        SequenceReader::Entry e = entry(m);
        e.cloud_message = m.message;
        reader_->entries_.push_back(std::move(e));
      }
    }
    std::stable_sort(
        reader_->entries_.begin(), reader_->entries_.end(),
        [](const SequenceReader::Entry& x, const SequenceReader::Entry& y) {
          return x.timestamp_ns < y.timestamp_ns;
        });
    return bag;
  }

 private:
  // The topic named by `flag`, or the best-ranked of `types` (rank returns
  // nullopt for a topic that does not qualify); -1 when there is none.
  absl::StatusOr<int> Choose(
      const std::string& flag, const char* what,
      const std::vector<std::string>& types,
      const std::function<std::optional<int>(int)>& rank) {
    const std::vector<RecordingTopic>& topics = rec_->topics();
    auto type_ok = [&](const RecordingTopic& t) {
      return std::find(types.begin(), types.end(), t.type) != types.end();
    };
    if (!flag.empty()) {
      const int i = FindTopic(topics, flag);
      if (i < 0 || !type_ok(topics[i]) || !Decodable(topics[i])) {
        return absl::InvalidArgumentError(absl::StrCat(
            rec_->path(), ": ", what, " topic ", flag,
            i < 0 ? " is not in the recording"
                  : absl::StrCat(" is ", topics[i].type, " in ",
                                 topics[i].encoding_name, " with ",
                                 topics[i].message_count, " messages; a ", what,
                                 " topic is ", absl::StrJoin(types, " or "),
                                 " in CDR or ROS 1 with messages"),
            ". The recording has:\n", rec_->DescribeTopics()));
      }
      return i;
    }
    std::vector<std::pair<int, int>> ranked;
    for (size_t i = 0; i < topics.size(); ++i) {
      if (!type_ok(topics[i]) || !Decodable(topics[i])) continue;
      if (std::optional<int> r = rank(static_cast<int>(i)); r.has_value())
        ranked.emplace_back(i, *r);
    }
    return Best(topics, ranked);
  }

  absl::StatusOr<std::optional<CameraIntrinsics>> Intrinsics(
      const std::string& flag, int image_topic, const char* what) {
    const std::vector<RecordingTopic>& topics = rec_->topics();
    int info = -1;
    if (!flag.empty()) {
      info = FindTopic(topics, flag);
      if (info < 0 || topics[info].type != kCameraInfo ||
          !Decodable(topics[info])) {
        return absl::InvalidArgumentError(absl::StrCat(
            rec_->path(), ": ", what, " info topic ", flag, " is not a ",
            kCameraInfo, " topic with messages. The recording has:\n",
            rec_->DescribeTopics()));
      }
    } else {
      info = FindTopic(topics, InfoTopicFor(topics[image_topic].name));
      if (info >= 0 &&
          (topics[info].type != kCameraInfo || !Decodable(topics[info])))
        info = -1;
    }
    if (info < 0) {
      notes_->push_back(absl::StrCat(
          what, " intrinsics: no ", InfoTopicFor(topics[image_topic].name),
          " (", kCameraInfo, "); from --intrinsics or the default"));
      return std::optional<CameraIntrinsics>();
    }
    for (const RecordingMessage& m : rec_->messages()) {
      if (m.topic != info) continue;
      DISCERN_ASSIGN_OR_RETURN(std::string bytes, rec_->Read(m));
      absl::StatusOr<RosCameraInfo> msg =
          DecodeCameraInfo(bytes, topics[info].encoding);
      absl::StatusOr<CameraIntrinsics> k =
          msg.ok() ? IntrinsicsFromCameraInfo(*msg) : msg.status();
      if (!k.ok()) {
        return absl::InvalidArgumentError(absl::StrCat(
            rec_->path(), ": ", topics[info].name, ": ", k.status().message()));
      }
      notes_->push_back(absl::StrFormat(
          "%s intrinsics: %s (%dx%d, fx %.2f fy %.2f cx %.2f cy %.2f)", what,
          topics[info].name, k->width, k->height, k->fx, k->fy, k->cx, k->cy));
      return std::optional<CameraIntrinsics>(*k);
    }
    return std::optional<CameraIntrinsics>();
  }

  // Header stamps of every message of topics `a` and `b` (-1 = none), in
  // one pass over the file (log time where the stamp is 0), each in time
  // order.
  absl::Status Stamps(int a, int b, std::vector<StampedMessage>* out_a,
                      std::vector<StampedMessage>* out_b) {
    const std::vector<RecordingMessage>& messages = rec_->messages();
    for (size_t i = 0; i < messages.size(); ++i) {
      const int topic = messages[i].topic;
      if (topic != a && topic != b) continue;
      const RecordingTopic& t = rec_->topics()[topic];
      std::vector<StampedMessage>* out = topic == a ? out_a : out_b;
      // The header is at the start: 4 + 8 + 4 bytes and the frame id.
      DISCERN_ASSIGN_OR_RETURN(std::string bytes,
                               rec_->ReadPrefix(messages[i], 4096));
      absl::StatusOr<RosHeader> h = DecodeHeader(bytes, t.encoding);
      if (!h.ok() && bytes.size() < messages[i].size) {
        // A frame id longer than the prefix.
        DISCERN_ASSIGN_OR_RETURN(bytes, rec_->Read(messages[i]));
        h = DecodeHeader(bytes, t.encoding);
      }
      if (!h.ok()) {
        return absl::InvalidArgumentError(
            absl::StrCat(rec_->path(), ": ", t.name, " message ", out->size(),
                         ": ", h.status().message()));
      }
      out->push_back({h->stamp_ns != 0 ? h->stamp_ns : messages[i].log_time_ns,
                      static_cast<int64_t>(i), h->frame_id});
    }
    for (std::vector<StampedMessage>* out : {out_a, out_b}) {
      std::stable_sort(out->begin(), out->end(),
                       [](const StampedMessage& x, const StampedMessage& y) {
                         return x.stamp_ns < y.stamp_ns;
                       });
    }
    return absl::OkStatus();
  }

  // colour_from_range out of /tf_static.
  absl::StatusOr<Eigen::Isometry3d> RangeToColor(
      const std::string& range_frame, const std::string& color_frame) {
    if (StripSlash(range_frame) == StripSlash(color_frame))
      return Eigen::Isometry3d::Identity();
    const std::vector<RecordingTopic>& topics = rec_->topics();
    std::map<std::string, std::pair<std::string, Eigen::Isometry3d>> parent_of;
    for (const RecordingMessage& m : rec_->messages()) {
      const RecordingTopic& t = topics[m.topic];
      if (t.name != "/tf_static" || t.type != kTfMessage ||
          t.encoding == MessageEncoding::kOther)
        continue;
      DISCERN_ASSIGN_OR_RETURN(std::string bytes, rec_->Read(m));
      absl::StatusOr<std::vector<RosTransform>> tf =
          DecodeTfMessage(bytes, t.encoding);
      if (!tf.ok())
        return absl::InvalidArgumentError(absl::StrCat(
            rec_->path(), ": /tf_static: ", tf.status().message()));
      for (const RosTransform& x : *tf)
        parent_of[StripSlash(x.child_frame_id)] = {
            StripSlash(x.header.frame_id), x.parent_from_child};
    }
    const auto [range_root, root_from_range] =
        RootOf(parent_of, StripSlash(range_frame));
    const auto [color_root, root_from_color] =
        RootOf(parent_of, StripSlash(color_frame));
    if (range_root != color_root) {
      warnings_->push_back(absl::StrCat(
          rec_->path(),
          ": /tf_static joins no transform from the depth frame \"",
          range_frame, "\" to the colour frame \"", color_frame,
          "\": taken as registered (identity)"));
      return Eigen::Isometry3d::Identity();
    }
    const Eigen::Isometry3d color_from_range =
        root_from_color.inverse() * root_from_range;
    const Eigen::Vector3d t = color_from_range.translation();
    notes_->push_back(
        absl::StrFormat("depth to colour: /tf_static %s -> %s, translation "
                        "(%.4f, %.4f, %.4f) m",
                        range_frame, color_frame, t.x(), t.y(), t.z()));
    return color_from_range;
  }

  const SequenceReaderOptions& options_;
  SequenceReader* reader_;
  std::vector<std::string>* warnings_;
  std::vector<std::string>* notes_;
  const Recording* rec_ = nullptr;
};

namespace {

// The recording file of a rosbag2 folder, from metadata.yaml.
absl::StatusOr<std::pair<SequenceLayout, fs::path>> FolderStorage(
    const fs::path& dir) {
  const fs::path meta = dir / "metadata.yaml";
  auto fail = [&](absl::string_view reason) {
    return absl::InvalidArgumentError(
        absl::StrCat(meta.string(), ": ", reason));
  };
  DISCERN_ASSIGN_OR_RETURN(std::string text, ReadFileBytes(meta.string()));
  DISCERN_RETURN_IF_ERROR(
      CheckSingleYamlDocument(text, "rosbag2 metadata is one mapping"));
  std::string storage, compression;
  std::vector<std::string> files;
  try {
    const YAML::Node root = YAML::Load(text)["rosbag2_bagfile_information"];
    if (!root || !root.IsMap())
      return fail("no rosbag2_bagfile_information mapping");
    if (root["storage_identifier"])
      storage = root["storage_identifier"].as<std::string>();
    if (root["compression_mode"])
      compression = root["compression_mode"].as<std::string>();
    if (root["relative_file_paths"] &&
        root["relative_file_paths"].IsSequence()) {
      for (const YAML::Node& f : root["relative_file_paths"])
        files.push_back(f.as<std::string>());
    }
  } catch (const YAML::Exception& e) {
    return fail(e.what());
  }
  if (!compression.empty() && compression != "NONE" && compression != "none")
    return fail(absl::StrCat("compression_mode ", compression,
                             " (a compressed rosbag2) is not read; decompress "
                             "it with ros2 bag convert"));
  SequenceLayout layout;
  if (storage == "mcap") {
    layout = SequenceLayout::kMcap;
  } else if (storage == "sqlite3" || storage.empty()) {
    layout = SequenceLayout::kRosbag2Sqlite;
  } else {
    return fail(absl::StrCat("storage_identifier \"", storage,
                             "\" is not read (mcap, sqlite3)"));
  }
  if (files.empty()) return fail("relative_file_paths lists no file");
  if (files.size() > 1) {
    return fail(absl::StrCat("a recording split into ", files.size(),
                             " files is not read as one; stream each file (",
                             absl::StrJoin(files, ", "), ")"));
  }
  fs::path file = dir / files[0];
  std::error_code ec;
  if (!fs::is_regular_file(file, ec)) {
    // Older rosbag2 versions list the name without its extension.
    fs::path with_ext = file;
    with_ext += layout == SequenceLayout::kMcap ? ".mcap" : ".db3";
    if (!fs::is_regular_file(with_ext, ec))
      return fail(absl::StrCat("lists ", files[0], ", which is not there"));
    file = with_ext;
  }
  return std::make_pair(layout, file);
}

}  // namespace

absl::StatusOr<SequenceLayout> BagScanner::DetectFolder(const fs::path& dir) {
  DISCERN_ASSIGN_OR_RETURN(auto storage, FolderStorage(dir));
  return storage.first;
}

absl::Status BagScanner::Scan(const fs::path& path, SequenceLayout layout,
                              const SequenceReaderOptions& options,
                              SequenceReader* reader) {
  fs::path file = path;
  std::error_code ec;
  if (fs::is_directory(path, ec)) {
    if (fs::is_regular_file(path / "metadata.yaml", ec)) {
      DISCERN_ASSIGN_OR_RETURN(auto storage, FolderStorage(path));
      if (storage.first != layout) {
        return absl::InvalidArgumentError(
            absl::StrCat(path.string(), ": metadata.yaml names ",
                         SequenceLayoutName(storage.first), " storage, not ",
                         SequenceLayoutName(layout)));
      }
      file = storage.second;
    } else {
      std::vector<fs::path> found;
      const char* want = layout == SequenceLayout::kMcap      ? ".mcap"
                         : layout == SequenceLayout::kRos1Bag ? ".bag"
                                                              : ".db3";
      for (const auto& entry : fs::directory_iterator(path, ec)) {
        const std::string ext =
            absl::AsciiStrToLower(entry.path().extension().string());
        if (ext == want) found.push_back(entry.path());
      }
      std::sort(found.begin(), found.end());
      if (found.size() != 1) {
        return absl::InvalidArgumentError(
            absl::StrCat(path.string(), ": ", found.size(), " ", want,
                         " files; name the one to play"));
      }
      file = found[0];
    }
  }
  absl::StatusOr<std::unique_ptr<Recording>> recording =
      layout == SequenceLayout::kMcap      ? OpenMcapFile(file.string())
      : layout == SequenceLayout::kRos1Bag ? OpenRos1Bag(file.string())
                                           : OpenRosbag2Sqlite(file.string());
  if (!recording.ok()) return recording.status();
  BagScanner::Scanner scanner(options, reader, &reader->warnings_,
                              &reader->notes_);
  DISCERN_ASSIGN_OR_RETURN(
      std::shared_ptr<BagTopics> bag,
      scanner.Run(std::shared_ptr<const Recording>(*std::move(recording))));
  reader->bag_ = std::move(bag);
  return absl::OkStatus();
}

absl::StatusOr<RgbdFrame> SequenceReader::ReadBagFrame(const Entry& e) const {
  const Recording& rec = *bag_->recording;
  const std::vector<RecordingTopic>& topics = rec.topics();
  auto message =
      [&](int64_t index,
          std::string* bytes) -> absl::StatusOr<const RecordingTopic*> {
    const RecordingMessage& m = rec.messages()[static_cast<size_t>(index)];
    DISCERN_ASSIGN_OR_RETURN(*bytes, rec.Read(m));
    return &topics[m.topic];
  };
  auto where = [&](const RecordingTopic& t, const absl::Status& s) {
    return absl::Status(s.code(), absl::StrCat(t.name, " at ", e.frame_id,
                                               " s: ", s.message()));
  };
  auto sized = [](CameraIntrinsics k, int width, int height) {
    if (k.width == 0 || k.height == 0) {
      k.width = width;
      k.height = height;
    }
    return k;
  };
  RgbdFrame frame;
  if (e.color_message >= 0) {
    std::string bytes;
    DISCERN_ASSIGN_OR_RETURN(const RecordingTopic* t,
                             message(e.color_message, &bytes));
    absl::StatusOr<DecodedColor> color;
    if (t->type == kImage) {
      absl::StatusOr<RosImage> m = DecodeImage(bytes, t->encoding);
      color = m.ok() ? ColorFromImage(*m) : m.status();
    } else {
      absl::StatusOr<RosCompressedImage> m =
          DecodeCompressedImage(bytes, t->encoding);
      color = m.ok() ? ColorFromCompressedImage(*m) : m.status();
    }
    if (!color.ok()) return where(*t, color.status());
    frame.color = std::move(color->image);
    frame.color_format = color->format;
    frame.color_intrinsics =
        sized(*color_intrinsics_, frame.color.cols, frame.color.rows);
  }
  if (e.depth_message >= 0) {
    std::string bytes;
    DISCERN_ASSIGN_OR_RETURN(const RecordingTopic* t,
                             message(e.depth_message, &bytes));
    absl::StatusOr<cv::Mat> depth;
    if (t->type == kImage) {
      absl::StatusOr<RosImage> m = DecodeImage(bytes, t->encoding);
      depth = m.ok() ? DepthFromImage(*m, depth_units_per_metre_) : m.status();
    } else {
      absl::StatusOr<RosCompressedImage> m =
          DecodeCompressedImage(bytes, t->encoding);
      depth = m.ok() ? DepthFromCompressedImage(*m, depth_units_per_metre_)
                     : m.status();
    }
    if (!depth.ok()) return where(*t, depth.status());
    frame.range_kind = RangeKind::kDepthImage;
    frame.depth = *std::move(depth);
    frame.range_intrinsics =
        sized(*depth_intrinsics_, frame.depth.cols, frame.depth.rows);
    frame.range_to_color = bag_->range_to_color;
  }
  if (e.cloud_message >= 0) {
    std::string bytes;
    DISCERN_ASSIGN_OR_RETURN(const RecordingTopic* t,
                             message(e.cloud_message, &bytes));
    absl::StatusOr<RosPointCloud2> m = DecodePointCloud2(bytes, t->encoding);
    absl::StatusOr<PointCloud> cloud =
        m.ok() ? CloudFromPointCloud2(*m) : m.status();
    if (!cloud.ok()) return where(*t, cloud.status());
    if (e.color_message < 0 && cloud->HasColors()) {
      // A coloured cloud is the whole frame, as a PCD file's: an organized one
      // on its grid, an unorganized one (a merged or LiDAR cloud) seen through
      // the recording's or the user's camera when there is one, else through
      // the virtual camera that sees all its points.
      ReadPcdFrameOptions o;
      o.intrinsics = sized(*color_intrinsics_, cloud->width, cloud->height);
      o.unorganized_in_intrinsics = intrinsics_given_;
      if (!cloud->IsOrganized() && intrinsics_given_)
        o.intrinsics = *color_intrinsics_;
      absl::StatusOr<RgbdFrame> f = FrameFromCloud(*std::move(cloud), o);
      if (!f.ok()) return where(*t, f.status());
      frame = *std::move(f);
    } else if (e.color_message < 0) {
      // A cloud without colours and no colour topic: a range-only frame on the
      // cloud's grid (an organized cloud with the recording's intrinsics) or
      // the virtual camera's.
      frame.range_kind = RangeKind::kPoints;
      if (cloud->IsOrganized() && intrinsics_given_)
        frame.range_intrinsics =
            sized(*color_intrinsics_, cloud->width, cloud->height);
      frame.points = *std::move(cloud);
      const absl::Status s = SetRangeOnlyColorGrid(frame);
      if (!s.ok()) return where(*t, s);
    } else {
      frame.range_kind = RangeKind::kPoints;
      cloud->colors.clear();  // the colour comes from the image
      frame.points = *std::move(cloud);
      frame.range_to_color = bag_->range_to_color;
    }
  }
  return frame;
}

}  // namespace discern::io
