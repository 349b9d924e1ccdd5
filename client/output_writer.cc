#include "client/output_writer.h"

#include <filesystem>
#include <system_error>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "client/label_image.h"
#include "client/result_json.h"
#include "core/io/image_io.h"

namespace discern::client {

std::string FileStem(const std::string& frame_id) {
  if (frame_id.empty()) return "frame";
  std::string out = frame_id;
  for (char& c : out) {
    const bool ok = (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') ||
                    (c >= '0' && c <= '9') || c == '.' || c == '_' || c == '-';
    if (!ok) c = '_';
  }
  if (out == "." || out == "..") out = "frame";
  return out;
}

absl::StatusOr<std::unique_ptr<OutputWriter>> OutputWriter::Create(
    const OutputOptions& options) {
  if (options.dir.empty())
    return absl::InvalidArgumentError("out: the output folder is empty");
  if (absl::Status s = Validate(options.overlay); !s.ok()) return s;
  std::error_code ec;
  std::filesystem::create_directories(options.dir, ec);
  if (!ec && options.overlays)
    std::filesystem::create_directories(options.dir + "/overlays", ec);
  if (ec)
    return absl::InternalError(absl::StrCat("out: cannot create \"",
                                            options.dir, "\": ", ec.message()));
  return std::unique_ptr<OutputWriter>(new OutputWriter(options));
}

absl::Status OutputWriter::Write(const FrameResult& result,
                                 const cv::Mat& rgb) {
  const std::string stem = FileStem(result.frame_id);
  absl::StatusOr<nlohmann::json> json = FrameResultToJson(result);
  if (!json.ok()) return json.status();
  const std::string json_path = absl::StrCat(options_.dir, "/", stem, ".json");
  if (absl::Status s = io::WriteFileBytes(json_path, json->dump(1) + "\n");
      !s.ok())
    return s;
  if (options_.labels) {
    absl::StatusOr<cv::Mat> labels = SceneLabels(result);
    if (!labels.ok()) return labels.status();
    if (absl::Status s = io::WritePng(
            absl::StrCat(options_.dir, "/", stem, "_labels.png"), *labels);
        !s.ok()) {
      return s;
    }
    if (!result.object_image.empty()) {
      if (absl::Status s = io::WritePng(
              absl::StrCat(options_.dir, "/", stem, "_objects.png"),
              result.object_image);
          !s.ok()) {
        return s;
      }
    }
  }
  if (options_.overlays) {
    absl::StatusOr<cv::Mat> overlay =
        DrawOverlay(rgb, result, options_.overlay);
    if (!overlay.ok()) return overlay.status();
    const std::string relative = absl::StrCat("overlays/", stem, ".png");
    if (absl::Status s =
            io::WritePng(absl::StrCat(options_.dir, "/", relative), *overlay);
        !s.ok())
      return s;
    double total_ms = 0.0;
    for (const StageTiming& t : result.timings) {
      if (t.stage == "total") total_ms = t.ms;
    }
    int posed = 0;
    for (const Detection& d : result.detections) posed += d.pose.has_value();
    frames_.push_back(
        {.frame_id = result.frame_id,
         .overlay_path = relative,
         .caption = absl::StrFormat(
             "%d objects among %d structures, %d planes, %d recognised "
             "(%d with a pose), server %.1f ms, round trip %.1f ms",
             result.object_count, result.structures.size(),
             result.planes.size(), result.detections.size(), posed, total_ms,
             result.latency_ms)});
  }
  ++frames_written_;
  return absl::OkStatus();
}

absl::Status OutputWriter::WriteReport(Report report) const {
  report.frames.insert(report.frames.end(), frames_.begin(), frames_.end());
  return client::WriteReport(report_path(), report);
}

}  // namespace discern::client
