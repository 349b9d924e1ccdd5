// File: client/rle.h
//
// COCO uncompressed run-length encoding of binary masks, exactly as pycocotools
// reads it: pixels are visited in column-major (Fortran) order, counts
// alternate between runs of 0 and runs of 1 and always start with a run of
// zeros (0 when the first pixel is set), and the counts sum to height * width.
// JSON form:
// {"size": [height, width], "counts": [...]}.
//
//   CocoRle rle = EncodeRle(mask);                          // mask: CV_8UC1,
//   nonzero = inside nlohmann::json j = RleToJson(rle);
//   DISCERN_ASSIGN_OR_RETURN(cv::Mat back, DecodeRle(rle));  // CV_8UC1, 255
//   inside

#ifndef DISCERN_CLIENT_RLE_H_
#define DISCERN_CLIENT_RLE_H_

#include <cstdint>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "core/common/label_image.h"
#include "nlohmann/json.hpp"
#include "opencv2/core.hpp"

namespace discern::client {

struct CocoRle {
  int height = 0;  // pixels, >= 0
  int width = 0;
  std::vector<uint32_t> counts;
  friend bool operator==(const CocoRle&, const CocoRle&) = default;
};

// OK, or kInvalidArgument naming the field: negative size, counts that do not
// sum to height * width, a zero run anywhere but first (pycocotools never
// writes one, and it would make the encoding ambiguous).
absl::Status Validate(const CocoRle& rle);

// The encoding of a whole-image mask. Errors (kInvalidArgument): `mask` not
// CV_8UC1.
absl::StatusOr<CocoRle> EncodeRle(const cv::Mat& mask);

// The encoding, in an image of width x height, of a box-sized mask as
// core::Structure holds it (CV_8UC1 of box.width() x box.height(), nonzero
// inside, pixel (x, y) = box_mask(y - box.y_min, x - box.x_min)). Parts of the
// box outside the image are clipped. Errors (kInvalidArgument): a negative
// image size, a box_mask that is not CV_8UC1 or not of the box's size.
absl::StatusOr<CocoRle> EncodeBoxMaskRle(const cv::Mat& box_mask,
                                         const PixelBox& box, int width,
                                         int height);

// The whole-image mask (CV_8UC1, 255 inside, 0 outside). Errors: those of
// Validate.
absl::StatusOr<cv::Mat> DecodeRle(const CocoRle& rle);

// Number of pixels inside, and the inclusive bounding box of the inside pixels
// (empty box when none).
int64_t RleArea(const CocoRle& rle);
PixelBox RleBoundingBox(const CocoRle& rle);

// {"size": [height, width], "counts": [...]}.
nlohmann::json RleToJson(const CocoRle& rle);

// The inverse of RleToJson. Errors (kInvalidArgument naming the key): not an
// object, "size" not two non-negative integers, "counts" not an array of
// non-negative integers (a string, COCO's compressed form, is refused by name),
// then those of Validate.
absl::StatusOr<CocoRle> RleFromJson(const nlohmann::json& json);

}  // namespace discern::client

#endif  // DISCERN_CLIENT_RLE_H_
