// File: core/io/pcd_io.cc
//
// The header is parsed and checked here first, so that every malformed or
// truncated file gets a precise absl::Status before PCL touches it (PCL reports
// its own errors only on the console and, for a file shorter than its header
// promises, may read past the end of the mapping). PCL then parses the header
// itself, and its reading (data format, body offset, size, every field's
// offset, type and count, point step) must equal this file's before PCL
// decodes the body: PCL copies as many bytes as *its* reading promises, so a
// header the two read differently (PCL matches keys and the DATA format by
// prefix and case-sensitively, stops the header at a blank line, replaces a
// repeated FIELDS line) would make it copy past the bytes checked here. A
// fuzzer found one: "DATA binary_compressEd" (kept in
// tests/fuzz/regressions/pcd/) was checked as binary_compressed here and copied
// as 768 plain binary bytes by PCL from a 520-byte body.

#include "core/io/pcd_io.h"

#include <pcl/PCLPointCloud2.h>
#include <pcl/common/io.h>
#include <pcl/console/print.h>
#include <pcl/exceptions.h>
#include <pcl/io/pcd_io.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <limits>
#include <mutex>
#include <set>
#include <sstream>

#include "absl/strings/ascii.h"
#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_join.h"
#include "absl/strings/str_split.h"
#include "absl/strings/string_view.h"
#include "core/common/status_macros.h"
#include "core/io/image_io.h"

namespace discern::io {
namespace {

struct PcdField {
  std::string name;
  int size = 4;
  char type = 'F';
  int count = 1;
};

struct PcdHeader {
  std::vector<PcdField> fields;
  int64_t width = -1;
  int64_t height = -1;
  int64_t points = -1;
  PcdDataFormat data_format = PcdDataFormat::kAscii;
  size_t body_offset = 0;  // first byte after the DATA line
  std::vector<double> viewpoint = {0, 0, 0, 1, 0, 0, 0};
  size_t PointSize() const {
    size_t s = 0;
    for (const PcdField& f : fields) s += static_cast<size_t>(f.size) * f.count;
    return s;
  }
  const PcdField* Find(absl::string_view name) const {
    for (const PcdField& f : fields) {
      if (f.name == name) return &f;
    }
    return nullptr;
  }
};

// Limits of a point's size and a grid's side. PCL keeps offsets and the point
// step in 32-bit integers; real files have points of a few hundred bytes.
constexpr int64_t kMaxPointBytes = int64_t{1} << 20;
constexpr int64_t kMaxSide = int64_t{1} << 31;

absl::Status HeaderError(absl::string_view entry, absl::string_view reason) {
  return absl::InvalidArgumentError(
      absl::StrCat("PCD header ", entry, ": ", reason));
}

absl::StatusOr<PcdHeader> ParseHeader(absl::string_view bytes) {
  PcdHeader h;
  std::vector<std::string> sizes, types, counts;
  bool have_fields = false, have_data = false;
  std::set<std::string> seen;  // the keys given so far
  size_t pos = 0;
  int line_no = 0;
  while (pos < bytes.size() && !have_data) {
    size_t end = bytes.find('\n', pos);
    const size_t next = end == absl::string_view::npos ? bytes.size() : end + 1;
    if (end == absl::string_view::npos) end = bytes.size();
    const absl::string_view raw = bytes.substr(pos, end - pos);
    const std::string line(absl::StripAsciiWhitespace(raw));
    pos = next;
    ++line_no;
    if (raw.empty() || (!line.empty() && line[0] == '#')) continue;
    if (line.empty()) {
      // PCL ends the header at a line of only blanks; it skips empty lines.
      return HeaderError(
          absl::StrCat("line ", line_no),
          "holds only blanks (PCL ends the header there); remove it");
    }
    std::vector<std::string> tok =
        absl::StrSplit(line, absl::ByAnyChar(" \t\r"), absl::SkipEmpty());
    const std::string key = tok[0];
    tok.erase(tok.begin());
    auto parse_int = [&](int64_t* out) -> absl::Status {
      if (tok.size() != 1 || !absl::SimpleAtoi(tok[0], out) || *out < 0) {
        return HeaderError(
            key, absl::StrCat("expected one non-negative integer, got '", line,
                              "'"));
      }
      return absl::OkStatus();
    };
    // PCL reads the field lines in this order only: it sizes the fields by
    // SIZE, types them by TYPE with those sizes, and allocates POINTS x the
    // point step known at that line; a repeated line replaces the earlier one.
    static constexpr const char* kOrder[] = {"FIELDS", "SIZE", "TYPE", "COUNT",
                                             "POINTS"};
    const std::string canonical = key == "COLUMNS" ? "FIELDS" : key;
    if (canonical != "VERSION" && !seen.insert(canonical).second) {
      return HeaderError(key, "is given twice");
    }
    const auto rank =
        std::find(std::begin(kOrder), std::end(kOrder), canonical);
    if (rank != std::end(kOrder)) {
      for (auto later = rank + 1; later != std::end(kOrder); ++later) {
        if (seen.count(*later) != 0) {
          return HeaderError(
              key, absl::StrCat("comes after ", *later,
                                " (the order is FIELDS, SIZE, TYPE, COUNT, "
                                "POINTS, DATA)"));
        }
      }
      // COUNT is optional; the others need every line before them.
      for (auto earlier = std::begin(kOrder); earlier != rank; ++earlier) {
        if (std::string_view(*earlier) != "COUNT" &&
            seen.count(*earlier) == 0) {
          return HeaderError(
              key, absl::StrCat("comes before ", *earlier,
                                " (the order is FIELDS, SIZE, TYPE, COUNT, "
                                "POINTS, DATA)"));
        }
      }
    }
    if (key == "VERSION") {
      continue;
    } else if (key == "FIELDS" || key == "COLUMNS") {
      if (tok.empty()) return HeaderError(key, "no field names");
      for (const std::string& name : tok) h.fields.push_back({name});
      have_fields = true;
    } else if (key == "SIZE") {
      sizes = tok;
    } else if (key == "TYPE") {
      types = tok;
    } else if (key == "COUNT") {
      counts = tok;
    } else if (key == "WIDTH") {
      DISCERN_RETURN_IF_ERROR(parse_int(&h.width));
    } else if (key == "HEIGHT") {
      DISCERN_RETURN_IF_ERROR(parse_int(&h.height));
    } else if (key == "POINTS") {
      DISCERN_RETURN_IF_ERROR(parse_int(&h.points));
    } else if (key == "VIEWPOINT") {
      if (tok.size() != 7)
        return HeaderError(key, "expected 7 numbers (tx ty tz qw qx qy qz)");
      for (int i = 0; i < 7; ++i) {
        if (!absl::SimpleAtod(tok[i], &h.viewpoint[i]) ||
            !std::isfinite(h.viewpoint[i])) {
          return HeaderError(
              key, absl::StrCat("'", tok[i], "' is not a finite number"));
        }
      }
    } else if (key == "DATA") {
      if (tok.size() != 1)
        return HeaderError(key, "expected ascii, binary or binary_compressed");
      // Exactly as PCL writes them: PCL reads the format case-sensitively and
      // by prefix ("binary_compressEd" is plain binary to it).
      const std::string& format = tok[0];
      if (format == "ascii") {
        h.data_format = PcdDataFormat::kAscii;
      } else if (format == "binary") {
        h.data_format = PcdDataFormat::kBinary;
      } else if (format == "binary_compressed") {
        h.data_format = PcdDataFormat::kBinaryCompressed;
      } else {
        return HeaderError(
            key, absl::StrCat("unknown format '", tok[0],
                              "' (ascii, binary or binary_compressed, in "
                              "lower case)"));
      }
      h.body_offset = pos;
      have_data = true;
    } else {
      return HeaderError(
          key, absl::StrCat("unknown header line '", line.substr(0, 60),
                            "' (not a PCD file, or a corrupt header)"));
    }
  }
  if (!have_data)
    return HeaderError("DATA",
                       "missing (the file is truncated or not a PCD file)");
  if (!have_fields) return HeaderError("FIELDS", "missing");
  const size_t n = h.fields.size();
  if (sizes.size() != n) {
    return HeaderError("SIZE", absl::StrCat("has ", sizes.size(),
                                            " entries for ", n, " FIELDS"));
  }
  if (types.size() != n) {
    return HeaderError("TYPE", absl::StrCat("has ", types.size(),
                                            " entries for ", n, " FIELDS"));
  }
  if (seen.count("COUNT") != 0 && counts.size() != n) {
    return HeaderError("COUNT", absl::StrCat("has ", counts.size(),
                                             " entries for ", n, " FIELDS"));
  }
  for (size_t i = 0; i < n; ++i) {
    PcdField& f = h.fields[i];
    int64_t v = 0;
    if (!absl::SimpleAtoi(sizes[i], &v) ||
        (v != 1 && v != 2 && v != 4 && v != 8)) {
      return HeaderError(
          "SIZE", absl::StrCat("field '", f.name, "' has size '", sizes[i],
                               "'; sizes are 1, 2, 4 or 8 bytes"));
    }
    f.size = static_cast<int>(v);
    if (types[i].size() != 1 ||
        absl::string_view("FUI").find(types[i][0]) == absl::string_view::npos) {
      return HeaderError(
          "TYPE", absl::StrCat("field '", f.name, "' has type '", types[i],
                               "'; types are F, U or I"));
    }
    f.type = types[i][0];
    if (f.type == 'F' && f.size != 4 && f.size != 8) {
      return HeaderError(
          "SIZE", absl::StrCat("field '", f.name, "' is F with size ", f.size,
                               "; floats are 4 or 8 bytes"));
    }
    if (!counts.empty()) {
      if (!absl::SimpleAtoi(counts[i], &v) || v < 1 || v > 1000000) {
        return HeaderError(
            "COUNT",
            absl::StrCat("field '", f.name, "' has count '", counts[i], "'"));
      }
      f.count = static_cast<int>(v);
    }
  }
  if (h.PointSize() > static_cast<size_t>(kMaxPointBytes)) {
    return HeaderError(
        "SIZE", absl::StrCat("a point of ", h.PointSize(),
                             " bytes (SIZE x COUNT over the fields) is over ",
                             kMaxPointBytes));
  }
  if (h.width < 0) return HeaderError("WIDTH", "missing");
  if (h.width > kMaxSide)
    return HeaderError("WIDTH", absl::StrCat(h.width, " is too large"));
  if (h.height < 0) h.height = 1;
  if (h.height > kMaxSide)
    return HeaderError("HEIGHT", absl::StrCat(h.height, " is too large"));
  if (h.points < 0) {
    // PCL reads no points without a POINTS line.
    if (h.width * h.height != 0) {
      return HeaderError(
          "POINTS",
          absl::StrCat("missing (WIDTH x HEIGHT = ", h.width * h.height, ")"));
    }
    h.points = 0;
  }
  if (h.width * h.height != h.points) {
    return HeaderError(
        "POINTS",
        absl::StrCat("WIDTH x HEIGHT = ", h.width, " x ", h.height, " = ",
                     h.width * h.height, " but POINTS = ", h.points));
  }
  if (h.points > (int64_t{1} << 31))
    return HeaderError("POINTS", absl::StrCat(h.points, " is too many"));
  return h;
}

// The fields this project reads must have the layout it expects.
absl::Status CheckFields(const PcdHeader& h) {
  for (const char* name : {"x", "y", "z"}) {
    const PcdField* f = h.Find(name);
    if (f == nullptr) {
      std::vector<std::string> names;
      for (const PcdField& g : h.fields) names.push_back(g.name);
      return absl::InvalidArgumentError(
          absl::StrCat("PCD FIELDS: no '", name, "' field (fields are ",
                       absl::StrJoin(names, " "), ")"));
    }
    if (f->type != 'F' || f->count != 1) {
      return absl::InvalidArgumentError(absl::StrCat(
          "PCD field '", name, "': must be one F4 or F8 value, got TYPE ",
          std::string(1, f->type), " SIZE ", f->size, " COUNT ", f->count));
    }
  }
  for (const char* name : {"rgb", "rgba"}) {
    const PcdField* f = h.Find(name);
    if (f != nullptr && (f->size != 4 || f->count != 1)) {
      return absl::InvalidArgumentError(absl::StrCat(
          "PCD field '", name, "': must be one 4-byte value, got SIZE ",
          f->size, " COUNT ", f->count));
    }
  }
  if (const PcdField* f = h.Find("label");
      f != nullptr && (f->type == 'F' || f->size > 4 || f->count != 1)) {
    return absl::InvalidArgumentError(absl::StrCat(
        "PCD field 'label': must be one integer of up to 4 bytes, got TYPE ",
        std::string(1, f->type), " SIZE ", f->size, " COUNT ", f->count));
  }
  return absl::OkStatus();
}

bool IsInfToken(absl::string_view t) {
  std::string s = absl::AsciiStrToLower(t);
  if (!s.empty() && (s[0] == '+' || s[0] == '-')) s.erase(0, 1);
  return s == "inf" || s == "infinity";
}

// Checks that the body holds what the header promises.
absl::Status CheckBody(const PcdHeader& h, absl::string_view bytes) {
  const absl::string_view body =
      bytes.substr(std::min(h.body_offset, bytes.size()));
  const size_t expected = static_cast<size_t>(h.points) * h.PointSize();
  switch (h.data_format) {
    case PcdDataFormat::kBinary:
      if (body.size() < expected) {
        return absl::InvalidArgumentError(absl::StrCat(
            "truncated PCD: DATA binary needs ", expected, " bytes for ",
            h.points, " points, the file has ", body.size()));
      }
      return absl::OkStatus();
    case PcdDataFormat::kBinaryCompressed: {
      if (h.points == 0) return absl::OkStatus();
      if (body.size() < 8) {
        return absl::InvalidArgumentError(
            "truncated PCD: DATA binary_compressed body lacks its 8-byte size "
            "header");
      }
      uint32_t compressed = 0, uncompressed = 0;
      std::memcpy(&compressed, body.data(), 4);
      std::memcpy(&uncompressed, body.data() + 4, 4);
      if (uncompressed != expected) {
        return absl::InvalidArgumentError(
            absl::StrCat("corrupt PCD: binary_compressed body decompresses to ",
                         uncompressed, " bytes, the header needs ", expected));
      }
      if (body.size() - 8 < compressed) {
        return absl::InvalidArgumentError(
            absl::StrCat("truncated PCD: binary_compressed body has ",
                         body.size() - 8, " of its ", compressed, " bytes"));
      }
      // LZF expands at most ~90x (a 3-byte back reference copies 264 bytes): a
      // header promising more is corrupt, and must not make the decoder
      // allocate that much.
      if (static_cast<uint64_t>(uncompressed) >
          uint64_t{compressed} * 100 + 1024) {
        return absl::InvalidArgumentError(absl::StrCat(
            "corrupt PCD: ", compressed, " compressed bytes cannot hold ",
            uncompressed, " bytes of points"));
      }
      return absl::OkStatus();
    }
    case PcdDataFormat::kAscii: {
      size_t values = 0;
      for (const PcdField& f : h.fields) values += f.count;
      int64_t line_no = 0;
      for (absl::string_view line : absl::StrSplit(body, '\n')) {
        // As PCL reads the body: only empty lines are skipped, every other
        // line is a point (PCL zero-fills one of the wrong length).
        if (line.empty()) continue;
        line = absl::StripAsciiWhitespace(line);
        if (line_no >= h.points) break;
        std::vector<absl::string_view> tok =
            absl::StrSplit(line, absl::ByAnyChar(" \t\r"), absl::SkipEmpty());
        if (tok.size() != values) {
          return absl::InvalidArgumentError(absl::StrCat(
              "corrupt or truncated PCD: ascii point ", line_no, " has ",
              tok.size(), " values, the header needs ", values));
        }
        size_t col = 0;
        for (const PcdField& f : h.fields) {
          if (f.name == "x" || f.name == "y" || f.name == "z") {
            if (IsInfToken(tok[col])) {
              return absl::InvalidArgumentError(absl::StrCat(
                  "PCD point ", line_no, ": infinite ", f.name, " coordinate"));
            }
          }
          for (int k = 0; k < f.count; ++k) {
            double v = 0;
            if (!absl::SimpleAtod(tok[col + k], &v) &&
                absl::AsciiStrToLower(tok[col + k]) != "nan") {
              return absl::InvalidArgumentError(absl::StrCat(
                  "corrupt PCD: ascii point ", line_no, " field '", f.name,
                  "' has '", tok[col + k], "', not a number"));
            }
          }
          col += f.count;
        }
        ++line_no;
      }
      if (line_no < h.points) {
        return absl::InvalidArgumentError(
            absl::StrCat("truncated PCD: DATA ascii has ", line_no,
                         " point lines, the header needs ", h.points));
      }
      return absl::OkStatus();
    }
  }
  return absl::OkStatus();
}

// Silences PCL's console while PCL runs (its messages must not be the only
// report of an error). Reference counted, so that concurrent readers do not
// serialise: the first one in saves the level, the last one out restores it.
class QuietPclConsole {
 public:
  QuietPclConsole() {
    std::lock_guard<std::mutex> lock(Mutex());
    if (Users()++ == 0) {
      Saved() = pcl::console::getVerbosityLevel();
      pcl::console::setVerbosityLevel(pcl::console::L_ALWAYS);
    }
  }
  ~QuietPclConsole() {
    std::lock_guard<std::mutex> lock(Mutex());
    if (--Users() == 0) pcl::console::setVerbosityLevel(Saved());
  }
  QuietPclConsole(const QuietPclConsole&) = delete;
  QuietPclConsole& operator=(const QuietPclConsole&) = delete;

 private:
  static std::mutex& Mutex() {
    static std::mutex m;
    return m;
  }
  static int& Users() {
    static int users = 0;
    return users;
  }
  static pcl::console::VERBOSITY_LEVEL& Saved() {
    static pcl::console::VERBOSITY_LEVEL level = pcl::console::L_INFO;
    return level;
  }
};

const pcl::PCLPointField* FindField(const pcl::PCLPointCloud2& c,
                                    absl::string_view name) {
  for (const pcl::PCLPointField& f : c.fields) {
    if (f.name == name) return &f;
  }
  return nullptr;
}

double ReadScalar(const uint8_t* p, uint8_t datatype) {
  switch (datatype) {
    case pcl::PCLPointField::INT8:
      return *reinterpret_cast<const int8_t*>(p);
    case pcl::PCLPointField::UINT8:
      return *p;
    case pcl::PCLPointField::INT16: {
      int16_t v;
      std::memcpy(&v, p, 2);
      return v;
    }
    case pcl::PCLPointField::UINT16: {
      uint16_t v;
      std::memcpy(&v, p, 2);
      return v;
    }
    case pcl::PCLPointField::INT32: {
      int32_t v;
      std::memcpy(&v, p, 4);
      return v;
    }
    case pcl::PCLPointField::UINT32: {
      uint32_t v;
      std::memcpy(&v, p, 4);
      return v;
    }
    case pcl::PCLPointField::FLOAT32: {
      float v;
      std::memcpy(&v, p, 4);
      return v;
    }
    case pcl::PCLPointField::FLOAT64: {
      double v;
      std::memcpy(&v, p, 8);
      return v;
    }
    default:
      return std::numeric_limits<double>::quiet_NaN();
  }
}

const char* FormatName(PcdDataFormat f) {
  switch (f) {
    case PcdDataFormat::kAscii:
      return "ascii";
    case PcdDataFormat::kBinary:
      return "binary";
    case PcdDataFormat::kBinaryCompressed:
      return "binary_compressed";
  }
  return "?";
}

// PCL's reading of the header (readHeader) must be this file's, field for
// field, before PCL decodes the body: PCL copies and indexes by its own
// reading, and only this file's was checked against the bytes.
absl::Status CheckPclReadsTheSameHeader(const PcdHeader& h,
                                        const pcl::PCLPointCloud2& c,
                                        int data_type, unsigned int data_idx) {
  auto differ = [](absl::string_view what, const auto& pcl_value,
                   const auto& ours) {
    return absl::InvalidArgumentError(absl::StrCat(
        "PCD header: PCL reads ", what, " as ", pcl_value, ", this reader as ",
        ours, " (a malformed header the two read differently)"));
  };
  const int ours_type = h.data_format == PcdDataFormat::kAscii    ? 0
                        : h.data_format == PcdDataFormat::kBinary ? 1
                                                                  : 2;
  // PCL's data_type: 0 ascii, 1 binary, 2 binary_compressed.
  if (data_type != ours_type) {
    return differ("DATA",
                  data_type == 0   ? "ascii"
                  : data_type == 1 ? "binary"
                                   : "binary_compressed",
                  FormatName(h.data_format));
  }
  if (data_idx != h.body_offset)
    return differ("the body's offset", data_idx, h.body_offset);
  if (c.width != h.width) return differ("WIDTH", c.width, h.width);
  if (c.height != h.height) return differ("HEIGHT", c.height, h.height);
  if (c.fields.size() != h.fields.size())
    return differ("the number of FIELDS", c.fields.size(), h.fields.size());
  size_t offset = 0;
  for (size_t i = 0; i < h.fields.size(); ++i) {
    const PcdField& f = h.fields[i];
    const pcl::PCLPointField& g = c.fields[i];
    if (g.name != f.name)
      return differ(absl::StrCat("field ", i, "'s name"), g.name, f.name);
    const std::string field = absl::StrCat("field '", f.name, "'");
    if (g.offset != offset)
      return differ(absl::StrCat(field, "'s offset"), g.offset, offset);
    if (static_cast<int>(g.datatype) != pcl::getFieldType(f.size, f.type) ||
        pcl::getFieldSize(g.datatype) != f.size) {
      return differ(absl::StrCat(field, "'s type"),
                    absl::StrCat(std::string(1, pcl::getFieldType(g.datatype)),
                                 pcl::getFieldSize(g.datatype)),
                    absl::StrCat(std::string(1, f.type), f.size));
    }
    if (g.count != static_cast<uint32_t>(f.count))
      return differ(absl::StrCat(field, "'s COUNT"), g.count, f.count);
    offset += static_cast<size_t>(f.size) * f.count;
  }
  if (c.point_step != h.PointSize())
    return differ("the point step", c.point_step, h.PointSize());
  const size_t bytes = static_cast<size_t>(h.points) * h.PointSize();
  if (c.data.size() != bytes)
    return differ("the size of the points", c.data.size(), bytes);
  return absl::OkStatus();
}

absl::StatusOr<PcdContents> Convert(const pcl::PCLPointCloud2& c,
                                    const PcdHeader& h) {
  const pcl::PCLPointField* fx = FindField(c, "x");
  const pcl::PCLPointField* fy = FindField(c, "y");
  const pcl::PCLPointField* fz = FindField(c, "z");
  if (fx == nullptr || fy == nullptr || fz == nullptr) {
    return absl::InvalidArgumentError(
        "PCD FIELDS: PCL found no x, y and z fields");
  }
  const pcl::PCLPointField* fc = FindField(c, "rgba");
  if (fc == nullptr) fc = FindField(c, "rgb");
  const pcl::PCLPointField* fl = FindField(c, "label");
  const size_t n = static_cast<size_t>(c.width) * c.height;
  if (static_cast<int64_t>(n) != h.points || c.data.size() < n * c.point_step) {
    return absl::InvalidArgumentError(absl::StrCat("corrupt PCD: PCL decoded ",
                                                   c.data.size(), " bytes for ",
                                                   h.points, " points"));
  }
  PcdContents out;
  out.data_format = h.data_format;
  out.cloud.width = static_cast<int>(c.width);
  out.cloud.height = static_cast<int>(c.height);
  out.cloud.points.resize(n);
  if (fc != nullptr) out.cloud.colors.resize(n);
  if (fl != nullptr) out.labels.resize(n);
  const size_t row_points = c.width;
  for (size_t i = 0; i < n; ++i) {
    // Points are contiguous (PCL's row_step depends on where WIDTH stood).
    const uint8_t* p = c.data.data() + i * c.point_step;
    const double x = ReadScalar(p + fx->offset, fx->datatype);
    const double y = ReadScalar(p + fy->offset, fy->datatype);
    const double z = ReadScalar(p + fz->offset, fz->datatype);
    if (std::isinf(x) || std::isinf(y) || std::isinf(z)) {
      return absl::InvalidArgumentError(
          absl::StrCat("PCD point ", i, " (column ", i % row_points, ", row ",
                       i / row_points, "): infinite coordinate (", x, ", ", y,
                       ", ", z, "); no reading must be NaN"));
    }
    if (std::isnan(x) || std::isnan(y) || std::isnan(z)) {
      out.cloud.points[i] = InvalidPoint();
    } else {
      out.cloud.points[i] = Eigen::Vector3f(
          static_cast<float>(x), static_cast<float>(y), static_cast<float>(z));
    }
    if (fc != nullptr) {
      uint32_t packed = 0;
      std::memcpy(&packed, p + fc->offset, 4);
      out.cloud.colors[i] = Rgb8{static_cast<uint8_t>((packed >> 16) & 0xff),
                                 static_cast<uint8_t>((packed >> 8) & 0xff),
                                 static_cast<uint8_t>(packed & 0xff)};
    }
    if (fl != nullptr)
      out.labels[i] =
          static_cast<int32_t>(ReadScalar(p + fl->offset, fl->datatype));
  }
  const std::vector<double>& v = h.viewpoint;
  Eigen::Quaterniond q(v[3], v[4], v[5], v[6]);
  if (q.norm() > 1e-9)
    q.normalize();
  else
    q = Eigen::Quaterniond::Identity();
  out.sensor_pose = Eigen::Isometry3d::Identity();
  out.sensor_pose.linear() = q.toRotationMatrix();
  out.sensor_pose.translation() = Eigen::Vector3d(v[0], v[1], v[2]);
  return out;
}

}  // namespace

absl::StatusOr<PcdContents> DecodePcd(std::string_view data) {
  const absl::string_view bytes(data.data(), data.size());
  DISCERN_ASSIGN_OR_RETURN(PcdHeader header, ParseHeader(bytes));
  DISCERN_RETURN_IF_ERROR(CheckFields(header));
  DISCERN_RETURN_IF_ERROR(CheckBody(header, bytes));
  if (header.points == 0) {
    // Nothing to decode (PCL would still read a binary_compressed size header
    // from the empty body).
    PcdContents empty;
    empty.data_format = header.data_format;
    return empty;
  }

  // PCL decodes from memory what PCDReader::read would decode from its file
  // mapping.
  pcl::PCLPointCloud2 cloud2;
  int result = -1;
  absl::Status mismatch;
  std::string exception;
  {
    QuietPclConsole quiet;
    try {
      pcl::PCDReader reader;
      Eigen::Vector4f origin;
      Eigen::Quaternionf orientation;
      int version = 0, data_type = 0;
      unsigned int data_idx = 0;
      std::istringstream stream{
          std::string(bytes.substr(0, header.body_offset))};
      result = reader.readHeader(stream, cloud2, origin, orientation, version,
                                 data_type, data_idx);
      if (result >= 0) {
        mismatch =
            CheckPclReadsTheSameHeader(header, cloud2, data_type, data_idx);
      }
      if (result >= 0 && mismatch.ok()) {
        if (data_type == 0) {
          std::istringstream body{std::string(bytes)};
          body.seekg(data_idx);
          result = reader.readBodyASCII(body, cloud2, version);
        } else {
          result = reader.readBodyBinary(
              reinterpret_cast<const unsigned char*>(bytes.data()), cloud2,
              version, data_type == 2, data_idx);
        }
      }
    } catch (const pcl::PCLException& e) {
      exception = e.detailedMessage();
    } catch (const std::exception& e) {
      exception = e.what();
    }
  }
  if (!exception.empty()) {
    return absl::InvalidArgumentError(
        absl::StrCat("corrupt PCD: PCL failed: ", exception));
  }
  DISCERN_RETURN_IF_ERROR(mismatch);
  if (result < 0) {
    return absl::InvalidArgumentError(absl::StrCat(
        "corrupt PCD: PCL could not decode the ",
        header.data_format == PcdDataFormat::kAscii    ? "ascii"
        : header.data_format == PcdDataFormat::kBinary ? "binary"
                                                       : "binary_compressed",
        " body (code ", result, ")"));
  }
  return Convert(cloud2, header);
}

absl::StatusOr<PcdContents> ReadPcdContents(const std::string& path) {
  DISCERN_ASSIGN_OR_RETURN(std::string bytes, ReadFileBytes(path));
  absl::StatusOr<PcdContents> contents = DecodePcd(bytes);
  if (!contents.ok()) {
    return absl::Status(contents.status().code(),
                        absl::StrCat(path, ": ", contents.status().message()));
  }
  return contents;
}

absl::StatusOr<PointCloud> ReadPcd(const std::string& path) {
  DISCERN_ASSIGN_OR_RETURN(PcdContents contents, ReadPcdContents(path));
  return std::move(contents.cloud);
}

absl::StatusOr<RgbdFrame> FrameFromOrganizedCloud(
    PointCloud cloud, const CameraIntrinsics& intrinsics) {
  if (!cloud.IsOrganized()) {
    return absl::InvalidArgumentError(
        absl::StrCat("cloud: is unorganized (", cloud.width, "x", cloud.height,
                     "); a frame needs an organized cloud"));
  }
  if (!cloud.HasColors())
    return absl::InvalidArgumentError("cloud: has no rgb/rgba colours");
  DISCERN_RETURN_IF_ERROR(Validate(cloud));
  if (absl::Status s = Validate(intrinsics); !s.ok()) {
    return absl::Status(s.code(), absl::StrCat("intrinsics: ", s.message()));
  }
  if (intrinsics.width != cloud.width || intrinsics.height != cloud.height) {
    return absl::InvalidArgumentError(absl::StrCat(
        "intrinsics: size ", intrinsics.width, "x", intrinsics.height,
        " differs from the cloud's ", cloud.width, "x", cloud.height));
  }
  RgbdFrame frame;
  frame.color = cv::Mat(cloud.height, cloud.width, CV_8UC3);
  for (int y = 0; y < cloud.height; ++y) {
    cv::Vec3b* row = frame.color.ptr<cv::Vec3b>(y);
    for (int x = 0; x < cloud.width; ++x) {
      const Rgb8& c = cloud.colors[static_cast<size_t>(y) * cloud.width + x];
      row[x] = cv::Vec3b(c.r, c.g, c.b);
    }
  }
  frame.color_format = ColorFormat::kRgb8;
  frame.color_intrinsics = intrinsics;
  frame.range_kind = RangeKind::kPoints;
  frame.points = std::move(cloud);
  frame.range_intrinsics = intrinsics;
  frame.range_to_color = Eigen::Isometry3d::Identity();
  return frame;
}

absl::StatusOr<RgbdFrame> FrameFromUnorganizedCloud(
    const PointCloud& cloud, const CameraIntrinsics& intrinsics,
    cv::Mat* owner) {
  if (cloud.IsOrganized()) {
    return absl::InvalidArgumentError(
        absl::StrCat("cloud: is organized (", cloud.width, "x", cloud.height,
                     "); it has its own grid"));
  }
  if (!cloud.HasColors())
    return absl::InvalidArgumentError("cloud: has no rgb/rgba colours");
  DISCERN_RETURN_IF_ERROR(Validate(cloud));
  if (absl::Status s = Validate(intrinsics); !s.ok()) {
    return absl::Status(s.code(), absl::StrCat("intrinsics: ", s.message()));
  }
  const int w = intrinsics.width, h = intrinsics.height;
  cv::Mat index(h, w, CV_32SC1, cv::Scalar(-1));
  size_t inside = 0;
  for (size_t i = 0; i < cloud.points.size(); ++i) {
    const Eigen::Vector3f& p = cloud.points[i];
    if (!IsValidPoint(p) || !(p.z() > 0.0f)) continue;
    const double u = intrinsics.fx * p.x() / p.z() + intrinsics.cx;
    const double v = intrinsics.fy * p.y() / p.z() + intrinsics.cy;
    if (!(u > -0.5 && v > -0.5 && u < w - 0.5 && v < h - 0.5)) continue;
    int32_t& slot = index.at<int32_t>(static_cast<int>(std::lround(v)),
                                      static_cast<int>(std::lround(u)));
    if (slot < 0) ++inside;
    if (slot < 0 || p.z() < cloud.points[slot].z())
      slot = static_cast<int32_t>(i);
  }
  if (inside == 0) {
    return absl::InvalidArgumentError(absl::StrCat(
        "cloud: none of its ", cloud.points.size(), " points falls inside the ",
        w, "x", h, " image of the camera"));
  }
  PointCloud grid = PointCloud::Organized(w, h);
  grid.colors.assign(grid.points.size(), Rgb8{0, 0, 0});
  for (int y = 0; y < h; ++y) {
    const int32_t* row = index.ptr<int32_t>(y);
    for (int x = 0; x < w; ++x) {
      if (row[x] < 0) continue;
      const size_t j = static_cast<size_t>(y) * w + x;
      grid.points[j] = cloud.points[row[x]];
      grid.colors[j] = cloud.colors[row[x]];
    }
  }
  if (owner != nullptr) *owner = index;
  return FrameFromOrganizedCloud(std::move(grid), intrinsics);
}

absl::StatusOr<RgbdFrame> FrameFromCloud(PointCloud cloud,
                                         const ReadPcdFrameOptions& options) {
  if (cloud.IsOrganized())
    return FrameFromOrganizedCloud(std::move(cloud), options.intrinsics);
  if (options.unorganized_in_intrinsics)
    return FrameFromUnorganizedCloud(cloud, options.intrinsics);
  DISCERN_ASSIGN_OR_RETURN(
      CameraIntrinsics k,
      VirtualCameraFor(cloud, options.virtual_width, options.virtual_height));
  return FrameFromUnorganizedCloud(cloud, k);
}

absl::StatusOr<RgbdFrame> ReadPcdFrame(const std::string& path,
                                       const ReadPcdFrameOptions& options) {
  DISCERN_ASSIGN_OR_RETURN(PointCloud cloud, ReadPcd(path));
  absl::StatusOr<RgbdFrame> frame = FrameFromCloud(std::move(cloud), options);
  if (!frame.ok())
    return absl::Status(frame.status().code(),
                        absl::StrCat(path, ": ", frame.status().message()));
  frame->frame_id = std::filesystem::path(path).stem().string();
  frame->timestamp_ns = options.timestamp_ns;
  return frame;
}

absl::Status WritePcd(const std::string& path, const PointCloud& cloud,
                      const WritePcdOptions& options,
                      const std::vector<int32_t>& labels) {
  DISCERN_RETURN_IF_ERROR(Validate(cloud));
  if (!labels.empty() && labels.size() != cloud.size()) {
    return absl::InvalidArgumentError(absl::StrCat(
        "labels: ", labels.size(), " labels for ", cloud.size(), " points"));
  }
  pcl::PCLPointCloud2 c;
  c.width = static_cast<uint32_t>(cloud.width);
  c.height = static_cast<uint32_t>(cloud.height);
  c.is_dense = cloud.CountValid() == cloud.size();
  uint32_t offset = 0;
  auto add = [&](const char* name, uint8_t datatype) {
    pcl::PCLPointField f;
    f.name = name;
    f.offset = offset;
    f.datatype = datatype;
    f.count = 1;
    c.fields.push_back(f);
    offset += 4;
  };
  add("x", pcl::PCLPointField::FLOAT32);
  add("y", pcl::PCLPointField::FLOAT32);
  add("z", pcl::PCLPointField::FLOAT32);
  if (cloud.HasColors())
    add(options.rgba ? "rgba" : "rgb", options.rgba
                                           ? pcl::PCLPointField::UINT32
                                           : pcl::PCLPointField::FLOAT32);
  if (!labels.empty()) add("label", pcl::PCLPointField::INT32);
  c.point_step = offset;
  c.row_step = offset * c.width;
  c.data.resize(static_cast<size_t>(offset) * cloud.size());
  for (size_t i = 0; i < cloud.size(); ++i) {
    uint8_t* p = c.data.data() + i * offset;
    std::memcpy(p, cloud.points[i].data(), 12);
    size_t o = 12;
    if (cloud.HasColors()) {
      const Rgb8& col = cloud.colors[i];
      const uint32_t packed = (options.rgba ? 0xff000000u : 0u) |
                              (uint32_t{col.r} << 16) | (uint32_t{col.g} << 8) |
                              uint32_t{col.b};
      std::memcpy(p + o, &packed, 4);
      o += 4;
    }
    if (!labels.empty()) std::memcpy(p + o, &labels[i], 4);
  }
  int result = -1;
  std::string exception;
  {
    QuietPclConsole quiet;
    try {
      pcl::PCDWriter writer;
      const Eigen::Vector4f origin = Eigen::Vector4f::Zero();
      const Eigen::Quaternionf orientation = Eigen::Quaternionf::Identity();
      switch (options.data_format) {
        case PcdDataFormat::kAscii:
          result = writer.writeASCII(path, c, origin, orientation, 8);
          break;
        case PcdDataFormat::kBinary:
          result = writer.writeBinary(path, c, origin, orientation);
          break;
        case PcdDataFormat::kBinaryCompressed:
          result = writer.writeBinaryCompressed(path, c, origin, orientation);
          break;
      }
    } catch (const pcl::PCLException& e) {
      exception = e.detailedMessage();
    } catch (const std::exception& e) {
      exception = e.what();
    }
  }
  if (!exception.empty() || result < 0) {
    return absl::InvalidArgumentError(
        absl::StrCat(path, ": PCL could not write the PCD file",
                     exception.empty() ? "" : ": ", exception));
  }
  return absl::OkStatus();
}

}  // namespace discern::io
