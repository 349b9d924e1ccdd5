// File: core/io/intrinsics_io.cc

#include "core/io/intrinsics_io.h"

#include <cmath>
#include <exception>
#include <optional>
#include <vector>

#include "absl/strings/ascii.h"
#include "absl/strings/match.h"
#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_split.h"
#include "absl/strings/string_view.h"
#include "core/common/status_macros.h"
#include "core/io/image_io.h"
#include "nlohmann/json.hpp"
#include "opencv2/core/persistence.hpp"

namespace discern::io {
namespace {

absl::Status Missing(absl::string_view field) {
  return absl::InvalidArgumentError(
      absl::StrCat("missing field '", field, "'"));
}

absl::Status Malformed(absl::string_view field, absl::string_view reason) {
  return absl::InvalidArgumentError(
      absl::StrCat("field '", field, "': ", reason));
}

absl::Status ValidatePrefixed(const CameraIntrinsics& k) {
  absl::Status s = Validate(k);
  if (s.ok()) return s;
  return absl::InvalidArgumentError(
      absl::StrCat("invalid intrinsics: ", s.message()));
}

// Up to 5 coefficients in OpenCV's order; longer models must have zeros beyond
// k3.
absl::Status SetDistortion(const std::vector<double>& d,
                           absl::string_view field, CameraIntrinsics* k) {
  for (size_t i = 0; i < d.size(); ++i) {
    if (!std::isfinite(d[i]))
      return Malformed(field,
                       absl::StrCat("coefficient ", i, " is not finite"));
    if (i < 5) {
      k->distortion[i] = d[i];
    } else if (d[i] != 0.0) {
      return Malformed(field,
                       absl::StrCat("coefficient ", i, " is ", d[i],
                                    "; only k1 k2 p1 p2 k3 are supported"));
    }
  }
  return absl::OkStatus();
}

// ---- JSON ----

absl::StatusOr<CameraIntrinsics> ParseJson(absl::string_view text) {
  const nlohmann::json j = nlohmann::json::parse(
      text.begin(), text.end(), nullptr, /*allow_exceptions=*/false);
  if (j.is_discarded()) return absl::InvalidArgumentError("JSON parse error");
  if (!j.is_object())
    return absl::InvalidArgumentError("JSON intrinsics must be an object");
  CameraIntrinsics k;
  for (const char* name : {"width", "height"}) {
    if (!j.contains(name)) return Missing(name);
    if (!j[name].is_number_integer())
      return Malformed(name, "must be an integer");
  }
  k.width = j["width"].get<int>();
  k.height = j["height"].get<int>();
  double* values[] = {&k.fx, &k.fy, &k.cx, &k.cy};
  const char* names[] = {"fx", "fy", "cx", "cy"};
  for (int i = 0; i < 4; ++i) {
    if (!j.contains(names[i])) return Missing(names[i]);
    if (!j[names[i]].is_number())
      return Malformed(names[i], "must be a number");
    *values[i] = j[names[i]].get<double>();
  }
  if (j.contains("distortion")) {
    const nlohmann::json& d = j["distortion"];
    if (!d.is_array())
      return Malformed("distortion", "must be an array of numbers");
    std::vector<double> coefficients;
    for (const nlohmann::json& v : d) {
      if (!v.is_number())
        return Malformed("distortion", "must be an array of numbers");
      coefficients.push_back(v.get<double>());
    }
    DISCERN_RETURN_IF_ERROR(SetDistortion(coefficients, "distortion", &k));
  }
  DISCERN_RETURN_IF_ERROR(ValidatePrefixed(k));
  return k;
}

// ---- PCL grabber XML ----

// The text of <tag>...</tag> inside `section`, or nullopt.
std::optional<absl::string_view> Tag(absl::string_view section,
                                     absl::string_view tag) {
  const std::string open = absl::StrCat("<", tag, ">"),
                    close = absl::StrCat("</", tag, ">");
  const size_t a = section.find(open);
  if (a == absl::string_view::npos) return std::nullopt;
  const size_t b = section.find(close, a + open.size());
  if (b == absl::string_view::npos) return std::nullopt;
  return absl::StripAsciiWhitespace(
      section.substr(a + open.size(), b - a - open.size()));
}

absl::StatusOr<double> TagNumber(absl::string_view section,
                                 absl::string_view where,
                                 absl::string_view tag) {
  std::optional<absl::string_view> text = Tag(section, tag);
  const std::string field = absl::StrCat(where, "/", tag);
  if (!text.has_value()) return Missing(field);
  double v = 0;
  if (!absl::SimpleAtod(*text, &v))
    return Malformed(field, absl::StrCat("'", *text, "' is not a number"));
  return v;
}

absl::StatusOr<CameraIntrinsics> GrabberSection(absl::string_view xml,
                                                absl::string_view name,
                                                int width, int height) {
  std::optional<absl::string_view> section = Tag(xml, name);
  if (!section.has_value()) return Missing(absl::StrCat("<", name, ">"));
  CameraIntrinsics k;
  DISCERN_ASSIGN_OR_RETURN(k.fx, TagNumber(*section, name, "focal_length_x"));
  DISCERN_ASSIGN_OR_RETURN(k.fy, TagNumber(*section, name, "focal_length_y"));
  DISCERN_ASSIGN_OR_RETURN(k.cx,
                           TagNumber(*section, name, "principal_point_x"));
  DISCERN_ASSIGN_OR_RETURN(k.cy,
                           TagNumber(*section, name, "principal_point_y"));
  if (width <= 0 || height <= 0) {
    return absl::InvalidArgumentError(
        "the PCL grabber XML stores no image size: set ReadIntrinsicsOptions "
        "width and height");
  }
  k.width = width;
  k.height = height;
  DISCERN_RETURN_IF_ERROR(ValidatePrefixed(k));
  return k;
}

bool IsGrabberXml(absl::string_view text) {
  return absl::StrContains(text, "<focal_length_x>") &&
         !absl::StrContains(text, "<opencv_storage>");
}

absl::StatusOr<PclGrabberCalibration> ParseGrabber(absl::string_view xml,
                                                   int width, int height) {
  PclGrabberCalibration c;
  DISCERN_ASSIGN_OR_RETURN(c.color, GrabberSection(xml, "rgb", width, height));
  DISCERN_ASSIGN_OR_RETURN(c.depth,
                           GrabberSection(xml, "depth", width, height));
  std::optional<absl::string_view> depth = Tag(xml, "depth");
  if (Tag(*depth, "z_multiplication_factor").has_value()) {
    DISCERN_ASSIGN_OR_RETURN(
        double factor, TagNumber(*depth, "depth", "z_multiplication_factor"));
    if (!std::isfinite(factor) || factor <= 0.0) {
      return Malformed("depth/z_multiplication_factor",
                       absl::StrCat("must be > 0, got ", factor));
    }
    c.depth_units_per_metre = 1.0 / factor;
  }
  return c;
}

// ---- OpenCV FileStorage ----

cv::FileNode FirstOf(const cv::FileStorage& fs,
                     std::initializer_list<const char*> names,
                     std::string* found) {
  for (const char* name : names) {
    cv::FileNode node = fs[name];
    if (!node.empty() && !node.isNone()) {
      *found = name;
      return node;
    }
  }
  return cv::FileNode();
}

absl::StatusOr<std::vector<double>> Numbers(const cv::FileNode& node,
                                            const std::string& field) {
  std::vector<double> out;
  cv::FileNode data = node;
  if (node.isMap()) {
    data = node["data"];
    if (data.empty() || !data.isSeq())
      return Malformed(field, "a matrix map needs a 'data' list");
  }
  if (data.isReal() || data.isInt()) {
    out.push_back(static_cast<double>(data));
    return out;
  }
  if (!data.isSeq())
    return Malformed(field, "must be a matrix or a list of numbers");
  for (const cv::FileNode& v : data) {
    if (v.isSeq()) {  // nested rows
      for (const cv::FileNode& w : v) {
        if (!w.isReal() && !w.isInt())
          return Malformed(field, "holds a non-number");
        out.push_back(static_cast<double>(w));
      }
    } else if (v.isReal() || v.isInt()) {
      out.push_back(static_cast<double>(v));
    } else {
      return Malformed(field, "holds a non-number");
    }
  }
  return out;
}

// OpenCV 4.6's YAML parser loops forever on a root mapping whose first key is
// indented when a later line is less indented than it and a comment follows
// (` h: 6` / `m #--` / `x`, fuzzing, kept in tests/fuzz/regressions/
// intrinsics/). In YAML such a line is an indentation error anyway, so it is
// refused before OpenCV sees the text. Blank lines, comment lines, directives
// (`%YAML`) and document markers (`---`, `...`) do not count. A document
// marker followed by text other than after a space (`---ight: 12`) made the
// parser loop too (fuzzing, kept in tests/fuzz/regressions/intrinsics/); no
// intrinsics file has a key starting with `---` or `...`, so it is refused.
absl::Status CheckYamlIndentation(absl::string_view text) {
  int line_no = 0, first_line = 0;
  size_t first_indent = absl::string_view::npos;
  for (absl::string_view line : absl::StrSplit(text, '\n')) {
    ++line_no;
    const absl::string_view content = absl::StripAsciiWhitespace(line);
    if (content.empty() || content[0] == '#') continue;
    const size_t indent = line.find_first_not_of(' ');
    if (indent == 0 && (absl::StartsWith(content, "---") ||
                        absl::StartsWith(content, "..."))) {
      if (content.size() > 3 && content[3] != ' ' && content[3] != '\t') {
        return absl::InvalidArgumentError(absl::StrCat(
            "YAML line ", line_no, " starts with '", content.substr(0, 3),
            "' followed by '", content.substr(3, 1),
            "' (a document marker stands alone or before a space)"));
      }
      continue;
    }
    if (indent == 0 && content[0] == '%') continue;
    if (first_indent == absl::string_view::npos) {
      first_indent = indent;
      first_line = line_no;
    } else if (indent < first_indent) {
      return absl::InvalidArgumentError(
          absl::StrCat("YAML line ", line_no, " is indented by ", indent,
                       ", less than the first key on line ", first_line, " (",
                       first_indent, ")"));
    }
  }
  return absl::OkStatus();
}

absl::StatusOr<CameraIntrinsics> ParseFileStorage(
    absl::string_view text, const ReadIntrinsicsOptions& options) {
  // OpenCV's FileStorage parsers scan the text as a C string: a NUL byte inside
  // it made the XML parser dereference a null pointer (fuzzing, kept in
  // tests/fuzz/regressions/intrinsics/). No text format holds one.
  if (const size_t nul = text.find('\0'); nul != absl::string_view::npos) {
    return absl::InvalidArgumentError(absl::StrCat(
        "a NUL byte at offset ", nul, " (not a text YAML/XML/JSON file)"));
  }
  // OpenCV 4.6's XML parser also dereferences a null pointer when the text
  // ends right after an attribute's '=' (`<a b=`, fuzzing, kept in
  // tests/fuzz/regressions/intrinsics/). A well-formed XML document ends with
  // '>' (its root's closing tag), so anything else is refused before OpenCV.
  if (absl::StartsWith(text, "<") &&
      !absl::EndsWith(absl::StripTrailingAsciiWhitespace(text), ">")) {
    return absl::InvalidArgumentError(
        "XML ends inside a tag or before its root element is closed (a "
        "well-formed XML file ends with '>')");
  }
  if (!absl::StartsWith(text, "<")) {
    DISCERN_RETURN_IF_ERROR(CheckYamlIndentation(text));
  }
  cv::FileStorage fs;
  try {
    if (!fs.open(std::string(text),
                 cv::FileStorage::READ | cv::FileStorage::MEMORY)) {
      return absl::InvalidArgumentError(
          "not an OpenCV FileStorage YAML/XML file, JSON or PCL grabber XML");
    }
  } catch (const cv::Exception& e) {
    return absl::InvalidArgumentError(
        absl::StrCat("OpenCV FileStorage parse error: ", e.what()));
  } catch (const std::exception& e) {
    // OpenCV's parser also lets std::length_error and the like escape on
    // malformed text (found by fuzz_intrinsics).
    return absl::InvalidArgumentError(
        absl::StrCat("OpenCV FileStorage parse error: ", e.what()));
  }
  try {
    CameraIntrinsics k;
    std::string name;
    // Image size.
    cv::FileNode w = FirstOf(fs, {"image_width", "width"}, &name);
    cv::FileNode h = FirstOf(fs, {"image_height", "height"}, &name);
    if (w.empty() || h.empty()) {
      if (options.width <= 0 || options.height <= 0)
        return Missing(w.empty() ? "image_width" : "image_height");
      k.width = options.width;
      k.height = options.height;
    } else {
      if (!w.isInt()) return Malformed("image_width", "must be an integer");
      if (!h.isInt()) return Malformed("image_height", "must be an integer");
      k.width = static_cast<int>(w);
      k.height = static_cast<int>(h);
    }
    // Camera matrix, or separate fx fy cx cy.
    cv::FileNode m = FirstOf(fs, {"camera_matrix", "K", "cameraMatrix"}, &name);
    if (!m.empty()) {
      DISCERN_ASSIGN_OR_RETURN(std::vector<double> v, Numbers(m, name));
      if (v.size() != 9)
        return Malformed(
            name, absl::StrCat("must be 3x3, has ", v.size(), " numbers"));
      if (std::abs(v[1]) > 1e-9)
        return Malformed(name, "skew (K[0][1] != 0) is not supported");
      if (std::abs(v[3]) > 1e-9 || std::abs(v[6]) > 1e-9 ||
          std::abs(v[7]) > 1e-9 || std::abs(v[8] - 1.0) > 1e-9) {
        return Malformed(name, "must have the form [fx 0 cx; 0 fy cy; 0 0 1]");
      }
      k.fx = v[0];
      k.cx = v[2];
      k.fy = v[4];
      k.cy = v[5];
    } else {
      double* values[] = {&k.fx, &k.fy, &k.cx, &k.cy};
      const char* names[] = {"fx", "fy", "cx", "cy"};
      if (fs["fx"].empty()) return Missing("camera_matrix");
      for (int i = 0; i < 4; ++i) {
        cv::FileNode n = fs[names[i]];
        if (n.empty()) return Missing(names[i]);
        if (!n.isReal() && !n.isInt())
          return Malformed(names[i], "must be a number");
        *values[i] = static_cast<double>(n);
      }
    }
    cv::FileNode d = FirstOf(
        fs, {"distortion_coefficients", "D", "dist_coeffs", "distCoeffs"},
        &name);
    if (!d.empty()) {
      DISCERN_ASSIGN_OR_RETURN(std::vector<double> v, Numbers(d, name));
      DISCERN_RETURN_IF_ERROR(SetDistortion(v, name, &k));
    }
    DISCERN_RETURN_IF_ERROR(ValidatePrefixed(k));
    return k;
  } catch (const cv::Exception& e) {
    return absl::InvalidArgumentError(
        absl::StrCat("OpenCV FileStorage read error: ", e.what()));
  } catch (const std::exception& e) {
    return absl::InvalidArgumentError(
        absl::StrCat("OpenCV FileStorage read error: ", e.what()));
  }
}

absl::StatusOr<CameraIntrinsics> Parse(absl::string_view text,
                                       const ReadIntrinsicsOptions& options) {
  const absl::string_view trimmed = absl::StripLeadingAsciiWhitespace(text);
  if (trimmed.empty())
    return absl::InvalidArgumentError("intrinsics file is empty");
  if (trimmed[0] == '{' && !absl::StrContains(trimmed.substr(0, 64), "%YAML"))
    return ParseJson(trimmed);
  if (IsGrabberXml(trimmed)) {
    DISCERN_ASSIGN_OR_RETURN(
        PclGrabberCalibration c,
        ParseGrabber(trimmed, options.width, options.height));
    return options.sensor == IntrinsicsSensor::kDepth ? c.depth : c.color;
  }
  return ParseFileStorage(trimmed, options);
}

absl::Status WithPath(const absl::Status& s, const std::string& path) {
  return absl::Status(s.code(), absl::StrCat(path, ": ", s.message()));
}

}  // namespace

absl::StatusOr<CameraIntrinsics> ParseIntrinsics(
    std::string_view text, const ReadIntrinsicsOptions& options) {
  return Parse(absl::string_view(text.data(), text.size()), options);
}

absl::StatusOr<CameraIntrinsics> ReadIntrinsics(
    const std::string& path, const ReadIntrinsicsOptions& options) {
  DISCERN_ASSIGN_OR_RETURN(std::string text, ReadFileBytes(path));
  absl::StatusOr<CameraIntrinsics> k = Parse(text, options);
  if (!k.ok()) return WithPath(k.status(), path);
  return k;
}

absl::StatusOr<PclGrabberCalibration> ReadPclGrabberCalibration(
    const std::string& path, int width, int height) {
  DISCERN_ASSIGN_OR_RETURN(std::string text, ReadFileBytes(path));
  if (!IsGrabberXml(text)) {
    return absl::InvalidArgumentError(
        absl::StrCat(path, ": not a PCL grabber XML (no <focal_length_x>)"));
  }
  absl::StatusOr<PclGrabberCalibration> c = ParseGrabber(text, width, height);
  if (!c.ok()) return WithPath(c.status(), path);
  return c;
}

absl::StatusOr<std::string> IntrinsicsToJson(const CameraIntrinsics& k) {
  DISCERN_RETURN_IF_ERROR(ValidatePrefixed(k));
  nlohmann::ordered_json j;
  j["width"] = k.width;
  j["height"] = k.height;
  j["fx"] = k.fx;
  j["fy"] = k.fy;
  j["cx"] = k.cx;
  j["cy"] = k.cy;
  if (k.HasDistortion()) j["distortion"] = k.distortion;
  return j.dump(2) + "\n";
}

absl::Status WriteIntrinsicsJson(const std::string& path,
                                 const CameraIntrinsics& intrinsics) {
  DISCERN_ASSIGN_OR_RETURN(std::string json, IntrinsicsToJson(intrinsics));
  return WriteFileBytes(path, json);
}

}  // namespace discern::io
