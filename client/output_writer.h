// File: client/output_writer.h
//
// Writes the per-frame files of `--out DIR`: `<frame_id>.json` always,
// `<frame_id>_labels.png` with --labels, `overlays/<frame_id>.png` with
// --overlays, and `index.html` (the report) with --report. Frame ids become
// file names with every character outside [A-Za-z0-9._-] replaced by '_'.
//
//   DISCERN_ASSIGN_OR_RETURN(auto writer, OutputWriter::Create({.dir = "out",
//   .labels = true})); DISCERN_RETURN_IF_ERROR(writer->Write(result, rgb));
//   DISCERN_RETURN_IF_ERROR(writer->WriteReport({.title = "stream"}));

#ifndef DISCERN_CLIENT_OUTPUT_WRITER_H_
#define DISCERN_CLIENT_OUTPUT_WRITER_H_

#include <memory>
#include <string>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "client/frame_result.h"
#include "client/overlay.h"
#include "client/report.h"
#include "opencv2/core.hpp"

namespace discern::client {

struct OutputOptions {
  std::string dir;        // created when missing (with parents); required
  bool labels = false;    // <frame_id>_labels.png
  bool overlays = false;  // overlays/<frame_id>.png
  OverlayOptions overlay;
};

// The file-name form of a frame id ("" becomes "frame").
std::string FileStem(const std::string& frame_id);

class OutputWriter {
 public:
  // Errors: kInvalidArgument for an empty dir or invalid overlay options;
  // kInternal when the folder cannot be created.
  static absl::StatusOr<std::unique_ptr<OutputWriter>> Create(
      const OutputOptions& options);

  // Writes the files of one frame. `rgb` (CV_8UC3 RGB or CV_8UC1) is needed for
  // overlays only. Errors: those of FrameResultToJson, SceneLabels, DrawOverlay
  // and the writers (with the path).
  absl::Status Write(const FrameResult& result, const cv::Mat& rgb);

  // index.html with `report` and the overlays written so far (when --overlays)
  // appended as its frames.
  absl::Status WriteReport(Report report) const;

  const std::string& dir() const { return options_.dir; }
  std::string overlay_dir() const { return options_.dir + "/overlays"; }
  std::string report_path() const { return options_.dir + "/index.html"; }
  int frames_written() const { return frames_written_; }

 private:
  explicit OutputWriter(OutputOptions options) : options_(std::move(options)) {}
  OutputOptions options_;
  std::vector<ReportFrame> frames_;
  int frames_written_ = 0;
};

}  // namespace discern::client

#endif  // DISCERN_CLIENT_OUTPUT_WRITER_H_
