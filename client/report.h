// File: client/report.h
//
// The index.html written by `--report`: a title, a summary (key -> value), the
// metrics table, and the overlay image of every frame (linked relatively, so
// the folder can be moved or served as is). Self-contained HTML, no scripts;
// all text is escaped.
//
//   Report report{.title = "stream synthetic"};
//   report.table = {.header = {"stage", "median ms"}, .rows = {{"total",
//   "41.0"}}}; DISCERN_RETURN_IF_ERROR(WriteReport(out_dir + "/index.html",
//   report));

#ifndef DISCERN_CLIENT_REPORT_H_
#define DISCERN_CLIENT_REPORT_H_

#include <string>
#include <utility>
#include <vector>

#include "absl/status/status.h"

namespace discern::client {

struct Table {
  std::vector<std::string> header;
  std::vector<std::vector<std::string>> rows;  // each of header's size
};

struct ReportFrame {
  std::string frame_id;
  std::string overlay_path;  // relative to the report's folder
  std::string caption;       // "14 structures, 41.2 ms"
};

struct Report {
  std::string title;
  std::vector<std::pair<std::string, std::string>> summary;
  std::vector<std::pair<std::string, Table>> tables;  // caption -> table
  std::vector<ReportFrame> frames;
};

// HTML with <, >, &, " and ' escaped.
std::string HtmlEscape(const std::string& text);

// The report as an HTML document. Errors (kInvalidArgument): a table row of
// another width than its header.
absl::Status RenderReport(const Report& report, std::string* html);

// RenderReport to `path`. Errors: those of RenderReport; kInternal when the
// file cannot be written.
absl::Status WriteReport(const std::string& path, const Report& report);

// A table as aligned plain text (for the terminal), columns padded to their
// widest cell.
std::string FormatTextTable(const Table& table);

}  // namespace discern::client

#endif  // DISCERN_CLIENT_REPORT_H_
