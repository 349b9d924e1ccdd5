// File: core/regionlets/frame_data.h
//
// The per-frame links between range points and colour pixels that all
// regionlets share: the range data in the colour camera's frame (organized
// range data optionally subsampled on its grid), each point's projection, and
// ONE Z-buffer painting with density-adapted radii (core/geometry/zbuffer.h).
// Every range labelling then maps to pixels through FrameData::owner without
// painting again, and every image labelling to points through
// FrameData::pixel_of_point. Range and colour resolutions may differ.
//
//   DISCERN_ASSIGN_OR_RETURN(FrameData data, PrepareFrame(frame,
//   {.range_target_width = 320}));

#ifndef DISCERN_CORE_REGIONLETS_FRAME_DATA_H_
#define DISCERN_CORE_REGIONLETS_FRAME_DATA_H_

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "core/common/rgbd_frame.h"
#include "core/geometry/zbuffer.h"
#include "core/regionlets/regionlet.h"

namespace discern::regionlets {

struct FrameDataOptions {
  // Organized range data wider than this (points per row) is subsampled on its
  // grid by the integer stride floor(width / range_target_width), so a 640-wide
  // Kinect grid becomes 320 wide and a 213-wide or 176-wide one is kept whole.
  // 0 keeps every point. [0, 16384].
  int range_target_width = 320;
  // A point is visible at its pixel when the painted owner there is at most
  // this fraction of depth nearer.
  float visibility_relative_jump = 0.05f;  // (0, 1]
  geometry::PaintRadiusOptions paint;      // density-adapted disc radii
};

absl::Status Validate(const FrameDataOptions& options);

// kInvalidArgument for an invalid frame (Validate(RgbdFrame)) or invalid
// options. A colour-only frame (RangeKind::kNone) gives FrameData without
// points (has_range false, owner all -1), for image segmentations only.
absl::StatusOr<FrameData> PrepareFrame(const RgbdFrame& frame,
                                       const FrameDataOptions& options = {});

}  // namespace discern::regionlets

#endif  // DISCERN_CORE_REGIONLETS_FRAME_DATA_H_
