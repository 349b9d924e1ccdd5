// File: core/io/intrinsics_io.cc

#include "core/io/intrinsics_io.h"

#include <algorithm>
#include <cmath>
#include <exception>
#include <filesystem>
#include <functional>
#include <map>
#include <optional>
#include <span>
#include <string>
#include <utility>
#include <vector>

#include "absl/strings/ascii.h"
#include "absl/strings/escaping.h"
#include "absl/strings/match.h"
#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_split.h"
#include "absl/strings/string_view.h"
#include "core/common/status_macros.h"
#include "core/io/image_io.h"
#include "core/io/yaml_text.h"
#include "nlohmann/json.hpp"
#include "tinyxml2.h"
#include "yaml-cpp/yaml.h"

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

// ---- Limits and numbers in text ----

// Calibration files are a few KB (the OpenCV and grabber seeds of the fuzz
// corpus are under 1 KB); a longer text is refused before a parser sees
// it. yaml-cpp's time and memory grow with the text (a key repeated 48 000
// times by an alias took it 0.57 s in 256 KB on a loaded machine), and 64 KiB
// is also the
// longest input the fuzz target is given, so fuzzing covers every length that
// reaches a parser.
constexpr size_t kMaxTextBytes = size_t{64} << 10;

// tinyxml2 compares each attribute with the earlier ones of its element, so its
// time grows with the square of an element's attribute count (0.7 s for 88 KB
// of attributes). OpenCV writes one attribute per matrix (type_id), the
// grabber none; an XML text with more '=' than this is refused.
constexpr int kMaxXmlEquals = 1000;

// At most this many numbers in one field: a camera matrix has 9, OpenCV's
// longest distortion model 14. The cap bounds the work on a list that repeats
// a YAML alias many times.
constexpr size_t kMaxFieldNumbers = 64;

// A token for an error message: quoted, escaped, at most 40 bytes of it.
std::string Quoted(absl::string_view token) {
  return absl::StrCat("'", absl::CHexEscape(token.substr(0, 40)),
                      token.size() > 40 ? "...'" : "'");
}

// Appends `v` to a field's numbers, up to kMaxFieldNumbers.
absl::Status PushNumber(double v, absl::string_view field,
                        std::vector<double>* out) {
  if (out->size() == kMaxFieldNumbers)
    return Malformed(
        field, absl::StrCat("holds more than ", kMaxFieldNumbers, " numbers"));
  out->push_back(v);
  return absl::OkStatus();
}

// Appends the whitespace-separated numbers of `text` (OpenCV XML writes a
// matrix's data and a plain list this way) to `out`.
absl::Status AppendNumbers(absl::string_view text, absl::string_view field,
                           std::vector<double>* out) {
  for (absl::string_view token :
       absl::StrSplit(text, absl::ByAnyChar(" \t\r\n"), absl::SkipEmpty())) {
    double v = 0;
    if (!absl::SimpleAtod(token, &v))
      return Malformed(field, absl::StrCat(Quoted(token), " is not a number"));
    DISCERN_RETURN_IF_ERROR(PushNumber(v, field, out));
  }
  return absl::OkStatus();
}

// The character data of an XML element: its text and CDATA children joined,
// comments skipped. An element that also holds elements is refused.
absl::StatusOr<std::string> ElementText(const tinyxml2::XMLElement& e,
                                        absl::string_view field) {
  std::string text;
  for (const tinyxml2::XMLNode* c = e.FirstChild(); c != nullptr;
       c = c->NextSibling()) {
    if (const tinyxml2::XMLText* t = c->ToText()) {
      absl::StrAppend(&text, t->Value());
    } else if (c->ToElement() != nullptr) {
      return Malformed(
          field, absl::StrCat("<", c->ToElement()->Name(), "> inside text"));
    }
  }
  return text;
}

// ---- PCL grabber XML ----

absl::StatusOr<double> ElementNumber(const tinyxml2::XMLElement& section,
                                     absl::string_view where, const char* tag) {
  const std::string field = absl::StrCat(where, "/", tag);
  const tinyxml2::XMLElement* e = section.FirstChildElement(tag);
  if (e == nullptr) return Missing(field);
  DISCERN_ASSIGN_OR_RETURN(const std::string text, ElementText(*e, field));
  double v = 0;
  if (!absl::SimpleAtod(text, &v))
    return Malformed(field, absl::StrCat(Quoted(text), " is not a number"));
  return v;
}

absl::StatusOr<CameraIntrinsics> GrabberSection(
    const tinyxml2::XMLDocument& doc, const char* name, int width, int height) {
  const tinyxml2::XMLElement* section = doc.FirstChildElement(name);
  if (section == nullptr) return Missing(absl::StrCat("<", name, ">"));
  CameraIntrinsics k;
  DISCERN_ASSIGN_OR_RETURN(k.fx,
                           ElementNumber(*section, name, "focal_length_x"));
  DISCERN_ASSIGN_OR_RETURN(k.fy,
                           ElementNumber(*section, name, "focal_length_y"));
  DISCERN_ASSIGN_OR_RETURN(k.cx,
                           ElementNumber(*section, name, "principal_point_x"));
  DISCERN_ASSIGN_OR_RETURN(k.cy,
                           ElementNumber(*section, name, "principal_point_y"));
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

// A NUL byte ends the text for C-string parsers, and no text format holds one.
absl::Status CheckNoNul(absl::string_view text) {
  if (const size_t nul = text.find('\0'); nul != absl::string_view::npos) {
    return absl::InvalidArgumentError(absl::StrCat(
        "a NUL byte at offset ", nul, " (not a text YAML/XML/JSON file)"));
  }
  return absl::OkStatus();
}

absl::Status ParseXml(absl::string_view text, tinyxml2::XMLDocument* doc) {
  DISCERN_RETURN_IF_ERROR(CheckNoNul(text));
  if (const auto equals = std::count(text.begin(), text.end(), '=');
      equals > kMaxXmlEquals) {
    return absl::InvalidArgumentError(
        absl::StrCat("XML with ", equals, " '=' signs (attributes); at most ",
                     kMaxXmlEquals, " are read"));
  }
  if (doc->Parse(text.data(), text.size()) != tinyxml2::XML_SUCCESS) {
    return absl::InvalidArgumentError(
        absl::StrCat("XML parse error: ", doc->ErrorStr()));
  }
  return absl::OkStatus();
}

// The grabber writes two root elements, <rgb> and <depth>; tinyxml2 reads a
// document with several roots.
absl::StatusOr<PclGrabberCalibration> ParseGrabber(absl::string_view xml,
                                                   int width, int height) {
  tinyxml2::XMLDocument doc;
  DISCERN_RETURN_IF_ERROR(ParseXml(xml, &doc));
  PclGrabberCalibration c;
  DISCERN_ASSIGN_OR_RETURN(c.color, GrabberSection(doc, "rgb", width, height));
  DISCERN_ASSIGN_OR_RETURN(c.depth,
                           GrabberSection(doc, "depth", width, height));
  const tinyxml2::XMLElement& depth = *doc.FirstChildElement("depth");
  if (depth.FirstChildElement("z_multiplication_factor") != nullptr) {
    DISCERN_ASSIGN_OR_RETURN(
        double factor,
        ElementNumber(depth, "depth", "z_multiplication_factor"));
    if (!std::isfinite(factor) || factor <= 0.0) {
      return Malformed("depth/z_multiplication_factor",
                       absl::StrCat("must be > 0, got ", factor));
    }
    c.depth_units_per_metre = 1.0 / factor;
  }
  return c;
}

// ---- OpenCV FileStorage YAML and XML ----
//
// Read with yaml-cpp and tinyxml2, not with cv::FileStorage: OpenCV 4.6's
// parsers crashed or looped forever on six malformed inputs that fuzzing found
// (five kept in tests/fuzz/regressions/intrinsics/), and each fix refused one
// more shape of text before OpenCV saw it. Both front ends reduce a file to the
// few top-level fields intrinsics need; the checks of their values are shared.

// One top-level field: a scalar, or the numbers of a matrix or list in
// row-major order.
struct StorageField {
  std::vector<double> numbers;
  bool is_scalar = false;
  bool is_integer = false;  // a scalar written as an integer
  std::string text;         // a scalar's text, for messages
};

// The fields by name; a name the file lacks is absent.
using StorageFields = std::map<std::string, StorageField, std::less<>>;

constexpr const char* kWidthNames[] = {"image_width", "width"};
constexpr const char* kHeightNames[] = {"image_height", "height"};
constexpr const char* kMatrixNames[] = {"camera_matrix", "K", "cameraMatrix"};
constexpr const char* kSeparateNames[] = {"fx", "fy", "cx", "cy"};
constexpr const char* kDistortionNames[] = {"distortion_coefficients", "D",
                                            "dist_coeffs", "distCoeffs"};

// The groups of alternative names of one field; a file's first name of a
// group is read, and the others of that group are ignored.
const std::span<const char* const> kFieldGroups[] = {
    kWidthNames,
    kHeightNames,
    kMatrixNames,
    std::span<const char* const>(&kSeparateNames[0], 1),
    std::span<const char* const>(&kSeparateNames[1], 1),
    std::span<const char* const>(&kSeparateNames[2], 1),
    std::span<const char* const>(&kSeparateNames[3], 1),
    kDistortionNames};

// Whether `name` is one of the field names above.
bool IsFieldName(absl::string_view name) {
  for (std::span<const char* const> group : kFieldGroups) {
    for (const char* n : group) {
      if (name == n) return true;
    }
  }
  return false;
}

// A file's top-level entries with a field name, by name (one walk over the
// file's entries; a name that appears twice is refused).
template <typename NodeT>
using FoundFields = std::map<std::string, NodeT, std::less<>>;

template <typename NodeT>
absl::Status AddFound(absl::string_view name, NodeT node,
                      FoundFields<NodeT>* found) {
  if (!found->emplace(std::string(name), std::move(node)).second)
    return Malformed(name, "appears twice");
  return absl::OkStatus();
}

// The fields of a file: of each group of alternative names, the first the file
// has is read by `read(node, name)`.
template <typename NodeT, typename Read>
absl::StatusOr<StorageFields> ReadFieldGroups(const FoundFields<NodeT>& found,
                                              Read read) {
  StorageFields fields;
  for (std::span<const char* const> group : kFieldGroups) {
    for (const char* name : group) {
      const auto it = found.find(name);
      if (it == found.end()) continue;
      DISCERN_ASSIGN_OR_RETURN(StorageField f, read(it->second, name));
      fields.emplace(name, std::move(f));
      break;
    }
  }
  return fields;
}

// Where a matrix states its size (OpenCV's rows and cols), the numbers must
// fill it.
absl::Status CheckMatrixSize(std::optional<int> rows, std::optional<int> cols,
                             size_t numbers, absl::string_view name) {
  if (!rows.has_value() || !cols.has_value()) return absl::OkStatus();
  if (*rows < 0 || *cols < 0 ||
      static_cast<int64_t>(*rows) * *cols != static_cast<int64_t>(numbers)) {
    return Malformed(
        name, absl::StrCat("is ", *rows, "x", *cols, " but its data holds ",
                           numbers, " numbers"));
  }
  return absl::OkStatus();
}

// A YAML scalar's number. Quoted and !!str scalars are strings, as OpenCV and
// the JSON reader take them; integers are decimal.
absl::Status YamlNumber(const YAML::Node& v, absl::string_view field,
                        double* out, bool* is_integer) {
  if (!v.IsScalar())
    return Malformed(field, "holds a list or map where a number belongs");
  if (v.Tag() == "!" || v.Tag() == "tag:yaml.org,2002:str") {
    return Malformed(field,
                     absl::StrCat("holds the string ", Quoted(v.Scalar()),
                                  " where a number belongs"));
  }
  int i = 0;
  if (absl::SimpleAtoi(v.Scalar(), &i)) {
    *out = i;
    *is_integer = true;
  } else if (!YAML::convert<double>::decode(v, *out)) {
    return Malformed(field,
                     absl::StrCat(Quoted(v.Scalar()), " is not a number"));
  }
  return absl::OkStatus();
}

// YAML: a scalar, a list (of numbers or of rows), or a map with a 'data' list
// (`!!opencv-matrix` or ROS camera_info's {rows, cols, data}).
absl::StatusOr<StorageField> YamlField(const YAML::Node& node,
                                       absl::string_view name) {
  StorageField f;
  if (node.IsScalar()) {
    double d = 0;
    DISCERN_RETURN_IF_ERROR(YamlNumber(node, name, &d, &f.is_integer));
    f.is_scalar = true;
    f.numbers.push_back(d);
    f.text = node.Scalar();
    return f;
  }
  const YAML::Node data = node.IsMap() ? node["data"] : node;
  if (node.IsMap() && (!data.IsDefined() || !data.IsSequence()))
    return Malformed(name, "a matrix map needs a 'data' list");
  if (!data.IsSequence())
    return Malformed(name, "must be a matrix or a list of numbers");
  auto add = [&](const YAML::Node& v) -> absl::Status {
    double d = 0;
    bool is_integer = false;
    DISCERN_RETURN_IF_ERROR(YamlNumber(v, name, &d, &is_integer));
    return PushNumber(d, name, &f.numbers);
  };
  // Numbers, or rows of numbers (all of them, of one length).
  const bool rows = data.size() > 0 && data[0].IsSequence();
  const size_t row_length = rows ? data[0].size() : 1;
  for (const YAML::Node& v : data) {
    if (v.IsSequence() != rows)
      return Malformed(name, "mixes numbers and rows");
    if (rows) {
      if (v.size() != row_length)
        return Malformed(name, "has rows of different lengths");
      for (const YAML::Node& w : v) DISCERN_RETURN_IF_ERROR(add(w));
    } else {
      DISCERN_RETURN_IF_ERROR(add(v));
    }
  }
  if (node.IsMap()) {
    auto dimension = [&](const char* key) -> std::optional<int> {
      const YAML::Node d = node[key];
      int v = 0;
      if (!d.IsDefined() || !d.IsScalar() || !absl::SimpleAtoi(d.Scalar(), &v))
        return std::nullopt;
      return v;
    };
    DISCERN_RETURN_IF_ERROR(CheckMatrixSize(
        dimension("rows"), dimension("cols"), f.numbers.size(), name));
  }
  return f;
}

absl::StatusOr<StorageFields> ReadYamlFields(absl::string_view text) {
  DISCERN_RETURN_IF_ERROR(CheckNoNul(text));
  // OpenCV writes its own directive, `%YAML:1.0`, which YAML 1.2 does not
  // know; yaml-cpp ignores unknown directives, so it is read as written.
  const std::string owned(text);
  YAML::Node root;
  try {
    root = YAML::Load(owned);
    if (root.IsMap()) {
      DISCERN_RETURN_IF_ERROR(
          CheckSingleYamlDocument(owned, "intrinsics are one mapping"));
    }
  } catch (const std::exception& e) {  // YAML::ParserException and the like
    return absl::InvalidArgumentError(
        absl::StrCat("YAML parse error: ", e.what()));
  }
  if (!root.IsMap()) {
    return absl::InvalidArgumentError(
        "not an OpenCV FileStorage YAML/XML file, JSON or PCL grabber XML (the "
        "text's top level is not a mapping)");
  }
  try {
    // One walk over the entries: a lookup per name would compare (and copy)
    // every key each time, and an alias makes long keys cheap to repeat.
    FoundFields<YAML::Node> found;
    for (const auto& kv : std::as_const(root)) {
      if (!kv.first.IsScalar() || kv.second.IsNull()) continue;
      const std::string& key = kv.first.Scalar();
      if (IsFieldName(key))
        DISCERN_RETURN_IF_ERROR(AddFound(key, kv.second, &found));
    }
    return ReadFieldGroups(found, [](const YAML::Node& node, const char* name) {
      return YamlField(node, name);
    });
  } catch (const std::exception& e) {
    return absl::InvalidArgumentError(
        absl::StrCat("YAML read error: ", e.what()));
  }
}

// XML: <opencv_storage> with one element per field. A matrix has a <data>
// child (type_id="opencv-matrix"); a list is its numbers as text, or <_>
// children (one per entry or row); a scalar is a single number.
absl::StatusOr<StorageField> XmlField(const tinyxml2::XMLElement& e,
                                      absl::string_view name) {
  StorageField f;
  if (const tinyxml2::XMLElement* data = e.FirstChildElement("data")) {
    DISCERN_ASSIGN_OR_RETURN(const std::string text, ElementText(*data, name));
    DISCERN_RETURN_IF_ERROR(AppendNumbers(text, name, &f.numbers));
    auto dimension = [&](const char* tag) -> std::optional<int> {
      const tinyxml2::XMLElement* d = e.FirstChildElement(tag);
      int v = 0;
      if (d == nullptr || d->GetText() == nullptr ||
          !absl::SimpleAtoi(d->GetText(), &v))
        return std::nullopt;
      return v;
    };
    DISCERN_RETURN_IF_ERROR(CheckMatrixSize(
        dimension("rows"), dimension("cols"), f.numbers.size(), name));
    return f;
  }
  if (const tinyxml2::XMLElement* item = e.FirstChildElement()) {
    for (const tinyxml2::XMLNode* c = e.FirstChild(); c != nullptr;
         c = c->NextSibling()) {
      const tinyxml2::XMLText* t = c->ToText();
      if (t != nullptr && !absl::StripAsciiWhitespace(t->Value()).empty())
        return Malformed(name, "mixes numbers and <_> items");
    }
    size_t row_length = 0;  // numbers per item, the same in every one
    for (const tinyxml2::XMLElement* first = item; item != nullptr;
         item = item->NextSiblingElement()) {
      if (absl::string_view(item->Name()) != "_")
        return Malformed(name, "must be a matrix or a list of numbers");
      DISCERN_ASSIGN_OR_RETURN(const std::string text,
                               ElementText(*item, name));
      const size_t before = f.numbers.size();
      DISCERN_RETURN_IF_ERROR(AppendNumbers(text, name, &f.numbers));
      if (item == first) {
        row_length = f.numbers.size() - before;
      } else if (f.numbers.size() - before != row_length) {
        return Malformed(name, "has <_> items of different lengths");
      }
    }
    return f;
  }
  DISCERN_ASSIGN_OR_RETURN(const std::string text, ElementText(e, name));
  DISCERN_RETURN_IF_ERROR(AppendNumbers(text, name, &f.numbers));
  if (f.numbers.size() == 1) {
    f.is_scalar = true;
    int i = 0;
    f.is_integer = absl::SimpleAtoi(text, &i);
    f.text = std::string(absl::StripAsciiWhitespace(text));
  }
  return f;
}

absl::StatusOr<StorageFields> ReadXmlFields(absl::string_view text) {
  tinyxml2::XMLDocument doc;
  DISCERN_RETURN_IF_ERROR(ParseXml(text, &doc));
  const tinyxml2::XMLElement* root = doc.FirstChildElement("opencv_storage");
  if (root == nullptr) {
    return absl::InvalidArgumentError(
        "not an OpenCV FileStorage XML file (no <opencv_storage> root) nor a "
        "PCL grabber XML");
  }
  // An empty element (<image_width/>) counts as absent, as a YAML null does.
  auto has_content = [](const tinyxml2::XMLElement& e) {
    for (const tinyxml2::XMLNode* c = e.FirstChild(); c != nullptr;
         c = c->NextSibling()) {
      if (c->ToElement() != nullptr) return true;
      if (const tinyxml2::XMLText* t = c->ToText();
          t != nullptr && !absl::StripAsciiWhitespace(t->Value()).empty())
        return true;
    }
    return false;
  };
  FoundFields<const tinyxml2::XMLElement*> found;
  for (const tinyxml2::XMLElement* e = root->FirstChildElement(); e != nullptr;
       e = e->NextSiblingElement()) {
    if (IsFieldName(e->Name()) && has_content(*e))
      DISCERN_RETURN_IF_ERROR(AddFound(e->Name(), e, &found));
  }
  return ReadFieldGroups(found,
                         [](const tinyxml2::XMLElement* e, const char* name) {
                           return XmlField(*e, name);
                         });
}

// The first of `names` the file has, or nullptr.
template <size_t N>
const StorageField* FirstOf(const StorageFields& fields,
                            const char* const (&names)[N], std::string* found) {
  for (const char* name : names) {
    if (auto it = fields.find(name); it != fields.end()) {
      *found = name;
      return &it->second;
    }
  }
  return nullptr;
}

absl::StatusOr<CameraIntrinsics> FromStorageFields(
    const StorageFields& fields, const ReadIntrinsicsOptions& options) {
  CameraIntrinsics k;
  std::string name, width_name, height_name;
  // Image size.
  const StorageField* w = FirstOf(fields, kWidthNames, &width_name);
  const StorageField* h = FirstOf(fields, kHeightNames, &height_name);
  if (w == nullptr || h == nullptr) {
    if (options.width <= 0 || options.height <= 0)
      return Missing(w == nullptr ? "image_width" : "image_height");
    k.width = options.width;
    k.height = options.height;
  } else {
    if (!w->is_integer || !h->is_integer) {
      const bool bad_w = !w->is_integer;
      const StorageField& bad = bad_w ? *w : *h;
      return Malformed(
          bad_w ? width_name : height_name,
          bad.is_scalar
              ? absl::StrCat("must be an integer, got ", Quoted(bad.text))
              : std::string("must be an integer, got a list"));
    }
    k.width = static_cast<int>(w->numbers[0]);
    k.height = static_cast<int>(h->numbers[0]);
  }
  // Camera matrix, or separate fx fy cx cy.
  if (const StorageField* m = FirstOf(fields, kMatrixNames, &name)) {
    const std::vector<double>& v = m->numbers;
    if (v.size() != 9)
      return Malformed(name,
                       absl::StrCat("must be 3x3, has ", v.size(), " numbers"));
    for (size_t i = 0; i < 9; ++i) {
      if (!std::isfinite(v[i]))
        return Malformed(name, absl::StrCat("entry ", i, " is not finite"));
    }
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
    if (!fields.contains("fx")) return Missing("camera_matrix");
    double* values[] = {&k.fx, &k.fy, &k.cx, &k.cy};
    for (int i = 0; i < 4; ++i) {
      auto it = fields.find(kSeparateNames[i]);
      if (it == fields.end()) return Missing(kSeparateNames[i]);
      if (!it->second.is_scalar)
        return Malformed(kSeparateNames[i], "must be a number");
      *values[i] = it->second.numbers[0];
    }
  }
  if (const StorageField* d = FirstOf(fields, kDistortionNames, &name))
    DISCERN_RETURN_IF_ERROR(SetDistortion(d->numbers, name, &k));
  DISCERN_RETURN_IF_ERROR(ValidatePrefixed(k));
  return k;
}

absl::StatusOr<CameraIntrinsics> ParseFileStorage(
    absl::string_view text, const ReadIntrinsicsOptions& options) {
  absl::StatusOr<StorageFields> fields =
      absl::StartsWith(text, "<") ? ReadXmlFields(text) : ReadYamlFields(text);
  if (!fields.ok()) return fields.status();
  return FromStorageFields(*fields, options);
}

absl::StatusOr<CameraIntrinsics> Parse(absl::string_view text,
                                       const ReadIntrinsicsOptions& options) {
  // A UTF-8 byte order mark (some Windows editors write one) is not content.
  absl::ConsumePrefix(&text, "\xEF\xBB\xBF");
  if (text.size() > kMaxTextBytes) {
    return absl::InvalidArgumentError(
        absl::StrCat("intrinsics text of ", text.size(),
                     " bytes; calibration files are a few KB, at most ",
                     kMaxTextBytes, " are read"));
  }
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

// The file's text; a file over kMaxTextBytes is refused before it is read.
absl::StatusOr<std::string> ReadIntrinsicsText(const std::string& path) {
  std::error_code ec;
  const std::uintmax_t size = std::filesystem::file_size(path, ec);
  if (!ec && size > kMaxTextBytes) {
    return absl::InvalidArgumentError(absl::StrCat(
        path, ": ", size, " bytes; calibration files are a few KB, at most ",
        kMaxTextBytes, " are read"));
  }
  return ReadFileBytes(path);
}

}  // namespace

absl::StatusOr<CameraIntrinsics> ParseIntrinsics(
    std::string_view text, const ReadIntrinsicsOptions& options) {
  return Parse(absl::string_view(text.data(), text.size()), options);
}

absl::StatusOr<CameraIntrinsics> ReadIntrinsics(
    const std::string& path, const ReadIntrinsicsOptions& options) {
  DISCERN_ASSIGN_OR_RETURN(std::string text, ReadIntrinsicsText(path));
  absl::StatusOr<CameraIntrinsics> k = Parse(text, options);
  if (!k.ok()) return WithPath(k.status(), path);
  return k;
}

absl::StatusOr<PclGrabberCalibration> ReadPclGrabberCalibration(
    const std::string& path, int width, int height) {
  DISCERN_ASSIGN_OR_RETURN(std::string text, ReadIntrinsicsText(path));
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
