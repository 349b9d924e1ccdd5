#include "client/report.h"

#include <algorithm>

#include "absl/strings/str_cat.h"
#include "core/io/image_io.h"

namespace discern::client {

std::string HtmlEscape(const std::string& text) {
  std::string out;
  out.reserve(text.size());
  for (char c : text) {
    switch (c) {
      case '<':
        out += "&lt;";
        break;
      case '>':
        out += "&gt;";
        break;
      case '&':
        out += "&amp;";
        break;
      case '"':
        out += "&quot;";
        break;
      case '\'':
        out += "&#39;";
        break;
      default:
        out += c;
    }
  }
  return out;
}

absl::Status RenderReport(const Report& report, std::string* html) {
  for (const auto& [caption, table] : report.tables) {
    for (size_t r = 0; r < table.rows.size(); ++r) {
      if (table.rows[r].size() != table.header.size()) {
        return absl::InvalidArgumentError(absl::StrCat(
            "tables[\"", caption, "\"].rows[", r, "]: ", table.rows[r].size(),
            " cells for ", table.header.size(), " columns"));
      }
    }
  }
  std::string& h = *html;
  h.clear();
  absl::StrAppend(
      &h,
      "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta "
      "charset=\"utf-8\">\n<title>",
      HtmlEscape(report.title), "</title>\n<style>\n",
      "body{font-family:sans-serif;margin:1.5em;background:#111;color:#ddd}\n",
      "table{border-collapse:collapse;margin:0.5em 0 1.5em}\n",
      "td,th{border:1px solid #555;padding:3px 8px;text-align:right}\n",
      "th{background:#222}td:first-child,th:first-child{text-align:left}\n",
      ".frames{display:flex;flex-wrap:wrap;gap:12px}\n",
      "figure{margin:0}figure img{max-width:480px;display:block}\n",
      "figcaption{font-size:0.85em;color:#aaa}\n</style>\n</"
      "head>\n<body>\n<h1>",
      HtmlEscape(report.title), "</h1>\n");
  if (!report.summary.empty()) {
    h += "<table class=\"summary\">\n";
    for (const auto& [key, value] : report.summary) {
      absl::StrAppend(&h, "<tr><th>", HtmlEscape(key), "</th><td>",
                      HtmlEscape(value), "</td></tr>\n");
    }
    h += "</table>\n";
  }
  for (const auto& [caption, table] : report.tables) {
    absl::StrAppend(&h, "<h2>", HtmlEscape(caption),
                    "</h2>\n<table class=\"metrics\">\n<tr>");
    for (const std::string& c : table.header)
      absl::StrAppend(&h, "<th>", HtmlEscape(c), "</th>");
    h += "</tr>\n";
    for (const std::vector<std::string>& row : table.rows) {
      h += "<tr>";
      for (const std::string& c : row)
        absl::StrAppend(&h, "<td>", HtmlEscape(c), "</td>");
      h += "</tr>\n";
    }
    h += "</table>\n";
  }
  if (!report.frames.empty()) {
    absl::StrAppend(&h, "<h2>Frames (", report.frames.size(),
                    ")</h2>\n<div class=\"frames\">\n");
    for (const ReportFrame& f : report.frames) {
      absl::StrAppend(&h, "<figure><a href=\"", HtmlEscape(f.overlay_path),
                      "\"><img src=\"", HtmlEscape(f.overlay_path), "\" alt=\"",
                      HtmlEscape(f.frame_id), "\" loading=\"lazy\"></a>",
                      "<figcaption>", HtmlEscape(f.frame_id), ": ",
                      HtmlEscape(f.caption), "</figcaption></figure>\n");
    }
    h += "</div>\n";
  }
  h += "</body>\n</html>\n";
  return absl::OkStatus();
}

absl::Status WriteReport(const std::string& path, const Report& report) {
  std::string html;
  if (absl::Status s = RenderReport(report, &html); !s.ok()) return s;
  return io::WriteFileBytes(path, html);
}

std::string FormatTextTable(const Table& table) {
  std::vector<size_t> widths(table.header.size(), 0);
  for (size_t c = 0; c < table.header.size(); ++c)
    widths[c] = table.header[c].size();
  for (const auto& row : table.rows) {
    for (size_t c = 0; c < row.size() && c < widths.size(); ++c)
      widths[c] = std::max(widths[c], row[c].size());
  }
  auto line = [&](const std::vector<std::string>& cells) {
    std::string out;
    for (size_t c = 0; c < widths.size(); ++c) {
      const std::string cell = c < cells.size() ? cells[c] : "";
      const std::string pad(widths[c] - std::min(widths[c], cell.size()), ' ');
      if (c > 0) out += "  ";
      out +=
          c == 0
              ? cell + pad
              : pad + cell;  // first column left-aligned, numbers right-aligned
    }
    while (!out.empty() && out.back() == ' ') out.pop_back();
    return out + "\n";
  };
  std::string out = line(table.header);
  size_t total = 0;
  for (size_t w : widths) total += w;
  out +=
      std::string(total + 2 * (widths.empty() ? 0 : widths.size() - 1), '-') +
      "\n";
  for (const auto& row : table.rows) out += line(row);
  return out;
}

}  // namespace discern::client
