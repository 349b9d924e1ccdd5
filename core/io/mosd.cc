// File: core/io/mosd.cc

#include "core/io/mosd.h"

#include <algorithm>
#include <filesystem>
#include <span>
#include <tuple>

#include "absl/strings/match.h"
#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/string_view.h"
#include "core/common/status_macros.h"
#include "core/io/pcd_io.h"

namespace discern::io {
namespace {

// "learn12" -> (false, 12), "test3" -> (true, 3); false when the stem is
// neither.
bool ParseSceneStem(const std::string& stem, bool* test, int* index) {
  absl::string_view digits;
  if (absl::StartsWith(stem, "learn")) {
    *test = false;
    digits = absl::string_view(stem).substr(5);
  } else if (absl::StartsWith(stem, "test")) {
    *test = true;
    digits = absl::string_view(stem).substr(4);
  } else {
    return false;
  }
  if (digits.empty() || !std::all_of(digits.begin(), digits.end(), [](char c) {
        return c >= '0' && c <= '9';
      })) {
    return false;
  }
  return absl::SimpleAtoi(digits, index);
}

}  // namespace

int MosdObjectLabel(int part_label) {
  if (part_label <= 0) return kMosdNoLabel;
  if (part_label < 10) return kMosdTableLabel;
  return part_label / 10;
}

std::string MosdCategory(int index, bool test) {
  struct Range {
    int first, last;
    const char* name;
  };
  static constexpr Range kLearn[] = {{0, 16, "boxes"},
                                     {17, 24, "stacked_boxes"},
                                     {25, 32, "occluded"},
                                     {33, 44, "cylindrical"}};
  static constexpr Range kTest[] = {
      {0, 15, "boxes"},        {16, 23, "stacked_boxes"}, {24, 30, "occluded"},
      {31, 42, "cylindrical"}, {43, 54, "mixed"},         {55, 65, "complex"}};
  for (const Range& r :
       test ? std::span<const Range>(kTest) : std::span<const Range>(kLearn)) {
    if (index >= r.first && index <= r.last) return r.name;
  }
  return "";
}

absl::StatusOr<MosdScene> ReadMosdScene(const std::string& path) {
  DISCERN_ASSIGN_OR_RETURN(PcdContents contents, ReadPcdContents(path));
  auto fail = [&](absl::string_view reason) {
    return absl::InvalidArgumentError(
        absl::StrCat(path, ": not an mOSD scene: ", reason));
  };
  if (contents.labels.empty()) return fail("the cloud has no 'label' field");
  if (!contents.cloud.HasColors())
    return fail("the cloud has no rgb/rgba field");
  for (size_t i = 0; i < contents.labels.size(); ++i) {
    if (contents.labels[i] < 0)
      return fail(
          absl::StrCat("negative label ", contents.labels[i], " at point ", i));
  }
  MosdScene scene;
  // An unorganized scene (its grid and invalid points dropped) is seen again
  // through the Kinect it was taken with; each pixel takes the label of the
  // point that owns it, 0 where none does.
  CameraIntrinsics intrinsics = KinectIntrinsics();
  std::vector<int32_t> labels;
  absl::StatusOr<RgbdFrame> frame;
  if (contents.cloud.IsOrganized()) {
    intrinsics.width = contents.cloud.width;
    intrinsics.height = contents.cloud.height;
    labels = std::move(contents.labels);
    frame = FrameFromOrganizedCloud(std::move(contents.cloud), intrinsics);
  } else {
    cv::Mat owner;
    frame = FrameFromUnorganizedCloud(contents.cloud, intrinsics, &owner);
    if (frame.ok()) {
      labels.assign(owner.total(), 0);
      for (int y = 0; y < owner.rows; ++y)
        for (int x = 0; x < owner.cols; ++x)
          if (const int32_t i = owner.at<int32_t>(y, x); i >= 0)
            labels[static_cast<size_t>(y) * owner.cols + x] =
                contents.labels[i];
    }
  }
  if (!frame.ok()) return fail(frame.status().message());
  scene.frame = *std::move(frame);
  const int w = scene.frame.color.cols, h = scene.frame.color.rows;
  scene.part_labels = cv::Mat(h, w, CV_32SC1);
  scene.object_labels = cv::Mat(h, w, CV_32SC1);
  int max_object = kMosdTableLabel;
  for (int y = 0; y < h; ++y) {
    int32_t* part = scene.part_labels.ptr<int32_t>(y);
    int32_t* object = scene.object_labels.ptr<int32_t>(y);
    for (int x = 0; x < w; ++x) {
      const int32_t label = labels[static_cast<size_t>(y) * w + x];
      part[x] = label;
      object[x] = MosdObjectLabel(label);
      max_object = std::max(max_object, object[x]);
    }
  }
  scene.num_objects = max_object - kMosdTableLabel;
  const std::string stem = std::filesystem::path(path).stem().string();
  scene.frame.frame_id = stem;
  bool test = false;
  int index = -1;
  if (ParseSceneStem(stem, &test, &index)) {
    scene.index = index;
    scene.category = MosdCategory(index, test);
  }
  return scene;
}

std::vector<std::string> ListMosdScenes(const std::string& dir) {
  std::vector<std::tuple<bool, int, std::string>> found;
  std::error_code ec;
  for (const auto& entry : std::filesystem::directory_iterator(dir, ec)) {
    if (!entry.is_regular_file(ec) || entry.path().extension() != ".pcd")
      continue;
    bool test = false;
    int index = -1;
    if (ParseSceneStem(entry.path().stem().string(), &test, &index)) {
      found.emplace_back(test, index, entry.path().string());
    }
  }
  std::sort(found.begin(), found.end());
  std::vector<std::string> paths;
  paths.reserve(found.size());
  for (auto& [test, index, path] : found) paths.push_back(std::move(path));
  return paths;
}

}  // namespace discern::io
