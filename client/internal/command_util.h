// File: client/internal/command_util.h
//
// Helpers shared by the subcommand implementations (not part of the client's
// API).

#ifndef DISCERN_CLIENT_INTERNAL_COMMAND_UTIL_H_
#define DISCERN_CLIENT_INTERNAL_COMMAND_UTIL_H_

#include <chrono>
#include <memory>
#include <ostream>
#include <string>

#include "absl/status/statusor.h"
#include "client/commands.h"
#include "client/foxglove_writer.h"
#include "client/frame_result.h"
#include "client/output_writer.h"
#include "client/report.h"
#include "client/stats.h"

namespace discern::client::client_internal {

absl::StatusOr<std::unique_ptr<DiscernClient>> Connect(
    const CommandContext& context);

// The pipeline whose structures the output files hold.
v1::Pipeline FirstPipeline(const v1::AnalyzeOptions& options);

// An OutputWriter for context.output, or nullptr when no --out was given.
// kInvalidArgument when --labels,
// --overlays or --report is given without --out.
absl::StatusOr<std::unique_ptr<OutputWriter>> MaybeWriter(
    const CommandContext& context);

// The --mcap writer, or null without --mcap.
absl::StatusOr<std::unique_ptr<FoxgloveWriter>> MaybeMcap(
    const CommandContext& context);

// "12 structures, best score -3.21 (cereal_box), 1 plane, 0 objects".
std::string ResultSummary(const FrameResult& result);

// The ranked structures as a table (rank, score, bbox, pixels, centroid,
// label), at most `max_rows`.
Table StructureTable(const FrameResult& result, int max_rows);

// One row per recognised object: label, confidence, inliers and its pose
// (source, translation in metres, quaternion xyzw, RMS reprojection error,
// PnP inliers), or "none" without one.
Table DetectionTable(const FrameResult& result);

// Rows "count, mean, p50, p90, p95, p99, max" for a latency summary.
Table LatencyTable(const std::string& name, const LatencySummary& s);

double MsBetween(std::chrono::steady_clock::time_point a,
                 std::chrono::steady_clock::time_point b);

}  // namespace discern::client::client_internal

#endif  // DISCERN_CLIENT_INTERNAL_COMMAND_UTIL_H_
