// File: core/structure/internal/options_internal.h
//
// The option table's range check, shared by SetStructureOption and
// Validate(StructureOptions), and the stage options DiscoverStructures derives
// from StructureOptions (also used by the benchmarks that run those stages on
// their own, so that they run them exactly as DiscoverStructures does).

#ifndef DISCERN_CORE_STRUCTURE_INTERNAL_OPTIONS_INTERNAL_H_
#define DISCERN_CORE_STRUCTURE_INTERNAL_OPTIONS_INTERNAL_H_

#include <string_view>

#include "absl/status/status.h"
#include "core/regionlets/build_regionlets.h"
#include "core/regionlets/frame_data.h"
#include "core/scoring/scoring.h"
#include "core/segmentation/range_graph.h"
#include "core/structure/ranking.h"
#include "core/structure/structure.h"

namespace discern::structure {

// kNotFound for an unknown name; kInvalidArgument naming it when `value` is
// outside its range or fractional for an integer option.
absl::Status CheckOptionRange(std::string_view name, double value);

// CheckOptionRange for every field of `options`.
absl::Status ValidateRanges(const StructureOptions& options);

// The options of each stage of DiscoverStructures for `options`.
regionlets::FrameDataOptions FrameDataOptionsOf(
    const StructureOptions& options);
segmentation::RangeGraphOptions RangeGraphOptionsOf(
    const StructureOptions& options);
regionlets::RegionletOptions RegionletOptionsOf(
    const StructureOptions& options);
scoring::ScoringOptions ScoringOptionsOf(const StructureOptions& options);
RankingOptions RankingOptionsOf(const StructureOptions& options);

}  // namespace discern::structure

#endif  // DISCERN_CORE_STRUCTURE_INTERNAL_OPTIONS_INTERNAL_H_
