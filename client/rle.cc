#include "client/rle.h"

#include <algorithm>
#include <string>

#include "absl/strings/str_cat.h"

namespace discern::client {
namespace {

// Appends runs in column-major order; `value` is the value of the run being
// counted.
class RunBuilder {
 public:
  void Add(bool inside, uint32_t n) {
    if (n == 0) return;
    if (inside != value_) {
      counts_.push_back(run_);
      run_ = 0;
      value_ = inside;
    }
    run_ += n;
  }
  std::vector<uint32_t> Finish() && {
    counts_.push_back(run_);
    return std::move(counts_);
  }

 private:
  std::vector<uint32_t> counts_;
  uint32_t run_ = 0;
  bool value_ = false;  // COCO starts with a run of zeros
};

}  // namespace

absl::Status Validate(const CocoRle& rle) {
  if (rle.height < 0 || rle.width < 0) {
    return absl::InvalidArgumentError(
        absl::StrCat("rle.size: must be non-negative, got [", rle.height, ", ",
                     rle.width, "]"));
  }
  uint64_t sum = 0;
  for (size_t i = 0; i < rle.counts.size(); ++i) {
    if (i > 0 && rle.counts[i] == 0) {
      return absl::InvalidArgumentError(
          absl::StrCat("rle.counts[", i, "]: zero-length run after the first"));
    }
    sum += rle.counts[i];
  }
  const uint64_t pixels =
      static_cast<uint64_t>(rle.height) * static_cast<uint64_t>(rle.width);
  if (sum != pixels) {
    return absl::InvalidArgumentError(
        absl::StrCat("rle.counts: sum to ", sum, " but size [", rle.height,
                     ", ", rle.width, "] has ", pixels, " pixels"));
  }
  return absl::OkStatus();
}

absl::StatusOr<CocoRle> EncodeRle(const cv::Mat& mask) {
  if (mask.type() != CV_8UC1) {
    return absl::InvalidArgumentError(
        absl::StrCat("mask: must be CV_8UC1, got type ", mask.type()));
  }
  RunBuilder runs;
  for (int x = 0; x < mask.cols; ++x) {
    for (int y = 0; y < mask.rows; ++y)
      runs.Add(mask.at<uint8_t>(y, x) != 0, 1);
  }
  return CocoRle{.height = mask.rows,
                 .width = mask.cols,
                 .counts = std::move(runs).Finish()};
}

absl::StatusOr<CocoRle> EncodeBoxMaskRle(const cv::Mat& box_mask,
                                         const PixelBox& box, int width,
                                         int height) {
  if (width < 0 || height < 0) {
    return absl::InvalidArgumentError(absl::StrCat(
        "image size: must be non-negative, got ", width, "x", height));
  }
  if (!box.empty() &&
      (box_mask.type() != CV_8UC1 || box_mask.cols != box.width() ||
       box_mask.rows != box.height())) {
    return absl::InvalidArgumentError(
        absl::StrCat("box_mask: must be CV_8UC1 of the box's size ",
                     box.width(), "x", box.height(), ", got ", box_mask.cols,
                     "x", box_mask.rows, " type ", box_mask.type()));
  }
  RunBuilder runs;
  const uint32_t h = static_cast<uint32_t>(height);
  for (int x = 0; x < width; ++x) {
    if (box.empty() || x < box.x_min || x > box.x_max) {
      runs.Add(false, h);
      continue;
    }
    const int y0 = std::max(0, box.y_min), y1 = std::min(height - 1, box.y_max);
    if (y0 > y1) {
      runs.Add(false, h);
      continue;
    }
    runs.Add(false, static_cast<uint32_t>(y0));
    for (int y = y0; y <= y1; ++y)
      runs.Add(box_mask.at<uint8_t>(y - box.y_min, x - box.x_min) != 0, 1);
    runs.Add(false, static_cast<uint32_t>(height - 1 - y1));
  }
  return CocoRle{
      .height = height, .width = width, .counts = std::move(runs).Finish()};
}

absl::StatusOr<cv::Mat> DecodeRle(const CocoRle& rle) {
  if (absl::Status s = Validate(rle); !s.ok()) return s;
  cv::Mat mask(rle.height, rle.width, CV_8UC1, cv::Scalar(0));
  if (rle.height == 0) return mask;
  uint64_t index = 0;
  bool inside = false;
  for (uint32_t n : rle.counts) {
    if (inside) {
      for (uint64_t i = index; i < index + n; ++i) {
        mask.at<uint8_t>(static_cast<int>(i % rle.height),
                         static_cast<int>(i / rle.height)) = 255;
      }
    }
    index += n;
    inside = !inside;
  }
  return mask;
}

int64_t RleArea(const CocoRle& rle) {
  int64_t area = 0;
  for (size_t i = 1; i < rle.counts.size(); i += 2) area += rle.counts[i];
  return area;
}

PixelBox RleBoundingBox(const CocoRle& rle) {
  PixelBox box;  // empty
  if (rle.height <= 0) return box;
  const int64_t h = rle.height;
  int64_t index = 0;
  bool any = false;
  for (size_t i = 0; i < rle.counts.size(); ++i) {
    const int64_t n = rle.counts[i];
    if (i % 2 == 1 && n > 0) {
      const int64_t first = index, last = index + n - 1;
      const int x0 = static_cast<int>(first / h),
                x1 = static_cast<int>(last / h);
      int y0 = static_cast<int>(first % h), y1 = static_cast<int>(last % h);
      if (x0 != x1) {
        y0 = 0;
        y1 = static_cast<int>(h - 1);
      }
      if (!any) {
        box = {x0, y0, x1, y1};
        any = true;
      } else {
        box.x_min = std::min(box.x_min, x0);
        box.x_max = std::max(box.x_max, x1);
        box.y_min = std::min(box.y_min, y0);
        box.y_max = std::max(box.y_max, y1);
      }
    }
    index += n;
  }
  return box;
}

nlohmann::json RleToJson(const CocoRle& rle) {
  return nlohmann::json{{"size", {rle.height, rle.width}},
                        {"counts", rle.counts}};
}

absl::StatusOr<CocoRle> RleFromJson(const nlohmann::json& json) {
  if (!json.is_object())
    return absl::InvalidArgumentError("rle: must be a JSON object");
  const auto size = json.find("size");
  if (size == json.end() || !size->is_array() || size->size() != 2 ||
      !(*size)[0].is_number_integer() || !(*size)[1].is_number_integer() ||
      (*size)[0].get<int64_t>() < 0 || (*size)[1].get<int64_t>() < 0 ||
      (*size)[0].get<int64_t>() > (1 << 20) ||
      (*size)[1].get<int64_t>() > (1 << 20)) {
    return absl::InvalidArgumentError(
        "rle.size: must be [height, width], two non-negative integers");
  }
  const auto counts = json.find("counts");
  if (counts == json.end())
    return absl::InvalidArgumentError("rle.counts: missing");
  if (counts->is_string()) {
    return absl::InvalidArgumentError(
        "rle.counts: a string is COCO's compressed RLE; this contract uses the "
        "uncompressed list of runs");
  }
  if (!counts->is_array())
    return absl::InvalidArgumentError(
        "rle.counts: must be an array of integers");
  CocoRle rle{.height = (*size)[0].get<int>(),
              .width = (*size)[1].get<int>(),
              .counts = {}};
  rle.counts.reserve(counts->size());
  for (size_t i = 0; i < counts->size(); ++i) {
    const nlohmann::json& c = (*counts)[i];
    if (!c.is_number_integer() || c.get<int64_t>() < 0 ||
        c.get<int64_t>() > UINT32_MAX) {
      return absl::InvalidArgumentError(
          absl::StrCat("rle.counts[", i, "]: must be a non-negative integer"));
    }
    rle.counts.push_back(c.get<uint32_t>());
  }
  if (absl::Status s = Validate(rle); !s.ok()) return s;
  return rle;
}

}  // namespace discern::client
