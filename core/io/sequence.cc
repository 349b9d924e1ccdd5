// File: core/io/sequence.cc

#include "core/io/sequence.h"

#include <fnmatch.h>

#include <algorithm>
#include <cmath>
#include <ctime>
#include <filesystem>
#include <functional>
#include <map>
#include <set>

#include "absl/strings/ascii.h"
#include "absl/strings/match.h"
#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "absl/strings/str_split.h"
#include "absl/strings/string_view.h"
#include "core/common/status_macros.h"
#include "core/io/image_io.h"
#include "core/io/internal/associate.h"
#include "core/io/internal/bag_scanner.h"
#include "core/io/intrinsics_io.h"
#include "core/io/pcd_io.h"

namespace discern::io {

namespace fs = std::filesystem;

namespace internal {

std::vector<std::pair<size_t, size_t>> Associate(const std::vector<Stamped>& a,
                                                 const std::vector<Stamped>& b,
                                                 int64_t max_ns) {
  struct Candidate {
    int64_t diff;
    size_t i, j;
  };
  std::vector<Candidate> candidates;
  size_t start = 0;
  for (size_t i = 0; i < a.size(); ++i) {
    while (start < b.size() && b[start].ns < a[i].ns - max_ns) ++start;
    for (size_t j = start; j < b.size() && b[j].ns <= a[i].ns + max_ns; ++j) {
      candidates.push_back({std::abs(a[i].ns - b[j].ns), i, j});
    }
  }
  std::stable_sort(
      candidates.begin(), candidates.end(),
      [](const Candidate& x, const Candidate& y) { return x.diff < y.diff; });
  std::vector<bool> used_a(a.size()), used_b(b.size());
  std::vector<std::pair<size_t, size_t>> pairs;
  for (const Candidate& c : candidates) {
    if (used_a[c.i] || used_b[c.j]) continue;
    used_a[c.i] = used_b[c.j] = true;
    pairs.emplace_back(c.i, c.j);
  }
  std::sort(pairs.begin(), pairs.end());
  return pairs;
}

}  // namespace internal

using internal::Associate;
using internal::Stamped;

namespace {

bool IsDir(const fs::path& p) {
  std::error_code ec;
  return fs::is_directory(p, ec);
}
bool IsFile(const fs::path& p) {
  std::error_code ec;
  return fs::is_regular_file(p, ec);
}

// Natural order: digit runs compare as numbers ("frame2" < "frame10").
bool NaturalLess(const std::string& a, const std::string& b) {
  size_t i = 0, j = 0;
  while (i < a.size() && j < b.size()) {
    if (absl::ascii_isdigit(a[i]) && absl::ascii_isdigit(b[j])) {
      size_t i2 = i, j2 = j;
      while (i2 < a.size() && absl::ascii_isdigit(a[i2])) ++i2;
      while (j2 < b.size() && absl::ascii_isdigit(b[j2])) ++j2;
      absl::string_view na = absl::string_view(a).substr(i, i2 - i);
      absl::string_view nb = absl::string_view(b).substr(j, j2 - j);
      while (na.size() > 1 && na[0] == '0') na.remove_prefix(1);
      while (nb.size() > 1 && nb[0] == '0') nb.remove_prefix(1);
      if (na.size() != nb.size()) return na.size() < nb.size();
      if (na != nb) return na < nb;
      i = i2;
      j = j2;
    } else {
      if (a[i] != b[j]) return a[i] < b[j];
      ++i;
      ++j;
    }
  }
  return a.size() - i < b.size() - j;
}

std::vector<fs::path> ListFiles(const fs::path& dir,
                                absl::string_view pattern) {
  std::vector<fs::path> out;
  std::error_code ec;
  const std::string pat(pattern);
  for (const auto& entry : fs::directory_iterator(dir, ec)) {
    if (!entry.is_regular_file(ec)) continue;
    if (fnmatch(pat.c_str(), entry.path().filename().c_str(), 0) == 0)
      out.push_back(entry.path());
  }
  std::sort(out.begin(), out.end(), [](const fs::path& a, const fs::path& b) {
    return NaturalLess(a.filename(), b.filename());
  });
  return out;
}

// "1305031102.175304" -> 1305031102175304000 exactly.
bool ParseSeconds(absl::string_view text, int64_t* ns) {
  const size_t dot = text.find('.');
  int64_t seconds = 0;
  if (!absl::SimpleAtoi(text.substr(0, dot), &seconds) || seconds < 0)
    return false;
  int64_t fraction = 0;
  if (dot != absl::string_view::npos) {
    absl::string_view digits = text.substr(dot + 1);
    if (digits.size() > 9) digits = digits.substr(0, 9);
    if (!digits.empty()) {
      if (!std::all_of(digits.begin(), digits.end(), absl::ascii_isdigit))
        return false;
      if (!absl::SimpleAtoi(digits, &fraction)) return false;
      for (size_t k = digits.size(); k < 9; ++k) fraction *= 10;
    }
  }
  *ns = seconds * 1000000000 + fraction;
  return true;
}

std::string FormatSeconds(int64_t ns) {
  if (ns % 1000 == 0)
    return absl::StrFormat("%d.%06d", ns / 1000000000,
                           (ns % 1000000000) / 1000);
  return absl::StrFormat("%d.%09d", ns / 1000000000, ns % 1000000000);
}

// "frame_20121214T142255.814212..." -> nanoseconds since the epoch (UTC).
std::optional<int64_t> GrabberTimestamp(absl::string_view name) {
  auto digits = [&](size_t from, size_t count) {
    if (from + count > name.size()) return false;
    for (size_t k = from; k < from + count; ++k) {
      if (!absl::ascii_isdigit(name[k])) return false;
    }
    return true;
  };
  size_t t = absl::string_view::npos;
  for (size_t k = 8; k + 6 < name.size(); ++k) {
    if (name[k] == 'T' && digits(k - 8, 8) && digits(k + 1, 6)) {
      t = k;
      break;
    }
  }
  if (t == absl::string_view::npos) return std::nullopt;
  const absl::string_view date = name.substr(t - 8, 8),
                          time = name.substr(t + 1, 6);
  auto num = [](absl::string_view s) {
    int v = 0;
    for (char c : s) v = v * 10 + (c - '0');
    return v;
  };
  std::tm tm{};
  tm.tm_year = num(date.substr(0, 4)) - 1900;
  tm.tm_mon = num(date.substr(4, 2)) - 1;
  tm.tm_mday = num(date.substr(6, 2));
  tm.tm_hour = num(time.substr(0, 2));
  tm.tm_min = num(time.substr(2, 2));
  tm.tm_sec = num(time.substr(4, 2));
  const time_t seconds = timegm(&tm);
  if (seconds < 0) return std::nullopt;
  int64_t fraction = 0;
  size_t pos = t + 7;
  if (pos < name.size() && name[pos] == '.') {
    int digits = 0;
    for (++pos;
         pos < name.size() && absl::ascii_isdigit(name[pos]) && digits < 9;
         ++pos, ++digits) {
      fraction = fraction * 10 + (name[pos] - '0');
    }
    for (; digits < 9; ++digits) fraction *= 10;
  }
  return static_cast<int64_t>(seconds) * 1000000000 + fraction;
}

absl::Status FileError(const fs::path& file, int line,
                       absl::string_view reason) {
  return absl::InvalidArgumentError(
      absl::StrCat(file.string(), ":", line, ": ", reason));
}

// Calls `fn(line_no, tokens)` for every line of `file` that is not blank or a
// '#' comment, its tokens split at any of `separators`; stops at the first
// error (reading the file, or `fn`'s).
absl::Status ForEachTextLine(
    const fs::path& file, const char* separators,
    const std::function<absl::Status(
        int line_no, const std::vector<absl::string_view>& tok)>& fn) {
  DISCERN_ASSIGN_OR_RETURN(std::string text, ReadFileBytes(file.string()));
  int line_no = 0;
  for (absl::string_view line : absl::StrSplit(text, '\n')) {
    ++line_no;
    line = absl::StripAsciiWhitespace(line);
    if (line.empty() || line[0] == '#') continue;
    const std::vector<absl::string_view> tok =
        absl::StrSplit(line, absl::ByAnyChar(separators), absl::SkipEmpty());
    if (absl::Status s = fn(line_no, tok); !s.ok()) return s;
  }
  return absl::OkStatus();
}

// A TUM list: "timestamp path" per line, '#' comments.
absl::StatusOr<std::vector<Stamped>> ReadTumList(const fs::path& file) {
  std::vector<Stamped> out;
  DISCERN_RETURN_IF_ERROR(ForEachTextLine(
      file, " \t", [&](int line_no, const std::vector<absl::string_view>& tok) {
        Stamped s;
        if (tok.size() < 2 || !ParseSeconds(tok[0], &s.ns)) {
          return FileError(file, line_no, "expected 'timestamp path'");
        }
        s.path = (file.parent_path() / std::string(tok[1])).string();
        out.push_back(std::move(s));
        return absl::OkStatus();
      }));
  std::stable_sort(
      out.begin(), out.end(),
      [](const Stamped& a, const Stamped& b) { return a.ns < b.ns; });
  return out;
}

struct StampedPose {
  int64_t ns = 0;
  Eigen::Isometry3d pose;
};

// "tx ty tz qx qy qz qw" (with a leading timestamp when `stamped`).
absl::StatusOr<std::vector<StampedPose>> ReadPoses(const fs::path& file,
                                                   bool stamped) {
  std::vector<StampedPose> out;
  const size_t n = stamped ? 8 : 7;
  DISCERN_RETURN_IF_ERROR(ForEachTextLine(
      file, " \t,",
      [&](int line_no, const std::vector<absl::string_view>& tok) {
        if (tok.size() != n) {
          return FileError(file, line_no,
                           absl::StrCat("expected ",
                                        stamped ? "'t tx ty tz qx qy qz qw'"
                                                : "'tx ty tz qx qy qz qw'",
                                        ", got ", tok.size(), " values"));
        }
        StampedPose p;
        if (stamped && !ParseSeconds(tok[0], &p.ns))
          return FileError(file, line_no, "bad timestamp");
        double v[7];
        for (int k = 0; k < 7; ++k) {
          if (!absl::SimpleAtod(tok[k + (stamped ? 1 : 0)], &v[k]) ||
              !std::isfinite(v[k])) {
            return FileError(
                file, line_no,
                absl::StrCat("value ", k + 1, " is not a finite number"));
          }
        }
        Eigen::Quaterniond q(v[6], v[3], v[4], v[5]);
        if (q.norm() < 1e-6)
          return FileError(file, line_no, "quaternion has zero norm");
        q.normalize();
        p.pose = Eigen::Isometry3d::Identity();
        p.pose.linear() = q.toRotationMatrix();
        p.pose.translation() = Eigen::Vector3d(v[0], v[1], v[2]);
        out.push_back(p);
        return absl::OkStatus();
      }));
  return out;
}

std::optional<fs::path> FindIntrinsicsFile(const fs::path& dir) {
  for (const char* name : {"intrinsics.json", "intrinsics.yaml",
                           "intrinsics.yml", "intrinsics.xml"}) {
    if (IsFile(dir / name)) return dir / name;
  }
  return std::nullopt;
}

std::optional<fs::path> FindGrabberXml(const fs::path& dir) {
  for (const fs::path& d : {dir, dir.parent_path()}) {
    std::vector<fs::path> xml = ListFiles(d, "camera_intrinsics*.xml");
    if (!xml.empty()) return xml.front();
  }
  return std::nullopt;
}

bool HasGlobChars(const std::string& s) {
  return s.find_first_of("*?[") != std::string::npos;
}

}  // namespace

const char* SequenceLayoutName(SequenceLayout layout) {
  switch (layout) {
    case SequenceLayout::kAuto:
      return "auto";
    case SequenceLayout::kTum:
      return "tum";
    case SequenceLayout::kPclGrabberPcd:
      return "pcl_grabber_pcd";
    case SequenceLayout::kPclGrabberTiff:
      return "pcl_grabber_tiff";
    case SequenceLayout::kPcdFiles:
      return "pcd_files";
    case SequenceLayout::kColorDepthPose:
      return "color_depth_pose";
    case SequenceLayout::kMcap:
      return "mcap";
    case SequenceLayout::kRosbag2Sqlite:
      return "rosbag2_sqlite3";
    case SequenceLayout::kRos1Bag:
      return "ros1_bag";
  }
  return "?";
}

absl::Status Validate(const SequenceReaderOptions& options) {
  if (!std::isfinite(options.max_time_difference_s) ||
      options.max_time_difference_s <= 0.0) {
    return absl::InvalidArgumentError(
        absl::StrCat("max_time_difference_s: must be finite and > 0, got ",
                     options.max_time_difference_s));
  }
  if (!std::isfinite(options.depth_units_per_metre) ||
      options.depth_units_per_metre < 0.0) {
    return absl::InvalidArgumentError(absl::StrCat(
        "depth_units_per_metre: must be 0 (layout default) or > 0, got ",
        options.depth_units_per_metre));
  }
  if (!std::isfinite(options.nominal_frame_rate_hz) ||
      options.nominal_frame_rate_hz <= 0.0) {
    return absl::InvalidArgumentError(
        absl::StrCat("nominal_frame_rate_hz: must be finite and > 0, got ",
                     options.nominal_frame_rate_hz));
  }
  if (!std::isfinite(options.start_s) || options.start_s < 0.0) {
    return absl::InvalidArgumentError(absl::StrCat(
        "start_s: must be finite and >= 0, got ", options.start_s));
  }
  if (!std::isfinite(options.duration_s) || options.duration_s < 0.0) {
    return absl::InvalidArgumentError(absl::StrCat(
        "duration_s: must be finite and >= 0 (0 = to the end), got ",
        options.duration_s));
  }
  if (options.intrinsics.has_value()) {
    if (absl::Status s = Validate(*options.intrinsics); !s.ok()) {
      return absl::InvalidArgumentError(
          absl::StrCat("intrinsics: ", s.message()));
    }
  }
  return absl::OkStatus();
}

// Builds a SequenceReader's frame list for each layout.
class SequenceScanner {
 public:
  SequenceScanner(const fs::path& path, const SequenceReaderOptions& options)
      : path_(path), options_(options) {}

  absl::StatusOr<std::unique_ptr<SequenceReader>> Scan() {
    reader_.reset(new SequenceReader());
    SequenceLayout layout = options_.layout;
    if (layout == SequenceLayout::kAuto) {
      DISCERN_ASSIGN_OR_RETURN(layout, Detect());
    }
    reader_->layout_ = layout;
    switch (layout) {
      case SequenceLayout::kTum:
        DISCERN_RETURN_IF_ERROR(ScanTum());
        break;
      case SequenceLayout::kPclGrabberPcd:
        DISCERN_RETURN_IF_ERROR(ScanGrabber(/*tiff=*/false));
        break;
      case SequenceLayout::kPclGrabberTiff:
        DISCERN_RETURN_IF_ERROR(ScanGrabber(/*tiff=*/true));
        break;
      case SequenceLayout::kPcdFiles:
        DISCERN_RETURN_IF_ERROR(ScanPcdFiles());
        break;
      case SequenceLayout::kColorDepthPose:
        DISCERN_RETURN_IF_ERROR(ScanColorDepthPose());
        break;
      case SequenceLayout::kMcap:
      case SequenceLayout::kRosbag2Sqlite:
      case SequenceLayout::kRos1Bag:
        DISCERN_RETURN_IF_ERROR(
            BagScanner::Scan(path_, layout, options_, reader_.get()));
        break;
      case SequenceLayout::kAuto:
        break;
    }
    // Explicit intrinsics win over any file.
    if (!options_.intrinsics_path.empty()) {
      DISCERN_ASSIGN_OR_RETURN(
          CameraIntrinsics k,
          ReadIntrinsics(options_.intrinsics_path, {.width = 0, .height = 0}));
      reader_->color_intrinsics_ = reader_->depth_intrinsics_ = k;
    }
    if (options_.intrinsics.has_value())
      reader_->color_intrinsics_ = reader_->depth_intrinsics_ =
          options_.intrinsics;
    reader_->intrinsics_given_ = reader_->color_intrinsics_.has_value();
    if (!reader_->color_intrinsics_.has_value())
      reader_->color_intrinsics_ = KinectIntrinsics();
    if (!reader_->depth_intrinsics_.has_value())
      reader_->depth_intrinsics_ = reader_->color_intrinsics_;
    if (options_.depth_units_per_metre > 0.0)
      reader_->depth_units_per_metre_ = options_.depth_units_per_metre;
    DISCERN_RETURN_IF_ERROR(KeepWindow());
    return std::move(reader_);
  }

 private:
  absl::Status Fail(absl::string_view reason) const {
    return absl::InvalidArgumentError(
        absl::StrCat(path_.string(), ": ", reason));
  }

  // Frames in [start_s, start_s + duration_s) from the first frame.
  absl::Status KeepWindow() {
    if (options_.start_s == 0.0 && options_.duration_s == 0.0)
      return absl::OkStatus();
    std::vector<SequenceReader::Entry>& entries = reader_->entries_;
    if (entries.empty()) return absl::OkStatus();
    const int64_t t0 = entries.front().timestamp_ns;
    const int64_t from =
        t0 + static_cast<int64_t>(std::llround(options_.start_s * 1e9));
    const int64_t to = options_.duration_s > 0.0
                           ? from + static_cast<int64_t>(
                                        std::llround(options_.duration_s * 1e9))
                           : INT64_MAX;
    const double span_s = (entries.back().timestamp_ns - t0) / 1e9;
    std::erase_if(entries, [&](const SequenceReader::Entry& e) {
      return e.timestamp_ns < from || e.timestamp_ns >= to;
    });
    if (entries.empty()) {
      return absl::OutOfRangeError(absl::StrFormat(
          "%s: no frames in [%.3f s, %s) of a sequence spanning %.3f s",
          path_.string(), options_.start_s,
          options_.duration_s > 0.0
              ? absl::StrFormat("%.3f s",
                                options_.start_s + options_.duration_s)
              : std::string("the end"),
          span_s));
    }
    return absl::OkStatus();
  }

  absl::StatusOr<SequenceLayout> Detect() const {
    const std::string ext = absl::AsciiStrToLower(path_.extension().string());
    if (IsFile(path_) && ext == ".mcap") return SequenceLayout::kMcap;
    if (IsFile(path_) && ext == ".db3") return SequenceLayout::kRosbag2Sqlite;
    if (IsFile(path_) && ext == ".bag") return SequenceLayout::kRos1Bag;
    if (IsDir(path_) && IsFile(path_ / "metadata.yaml")) {
      return BagScanner::DetectFolder(path_);
    }
    if (HasGlobChars(path_.filename().string()) || IsFile(path_))
      return SequenceLayout::kPcdFiles;
    std::error_code ec;
    if (!fs::exists(path_, ec))
      return absl::NotFoundError(
          absl::StrCat(path_.string(), ": no such file or folder"));
    if (IsFile(path_ / "rgb.txt") || IsFile(path_ / "associations.txt"))
      return SequenceLayout::kTum;
    if (!ListFiles(path_ / "pcd", "*.pcd").empty())
      return SequenceLayout::kPclGrabberPcd;
    if (!ListFiles(path_ / "tiff", "*_depth.tif*").empty() ||
        !ListFiles(path_, "*_depth.tif*").empty()) {
      return SequenceLayout::kPclGrabberTiff;
    }
    if (IsDir(path_ / "color") && IsDir(path_ / "depth"))
      return SequenceLayout::kColorDepthPose;
    if (!ListFiles(path_, "*.pcd").empty()) return SequenceLayout::kPcdFiles;
    if (!ListFiles(path_, "*.mcap").empty()) return SequenceLayout::kMcap;
    if (!ListFiles(path_, "*.db3").empty())
      return SequenceLayout::kRosbag2Sqlite;
    if (!ListFiles(path_, "*.bag").empty()) return SequenceLayout::kRos1Bag;
    return Fail(
        "no known sequence layout (expected rgb.txt + depth.txt, pcd/ or tiff/ "
        "of a PCL grabber, color/ + depth/, "
        "or .pcd files, an .mcap, .db3 or .bag recording or a rosbag2 folder)");
  }

  absl::Status ScanTum() {
    std::vector<Stamped> rgb, depth;
    std::vector<std::pair<size_t, size_t>> pairs;
    if (IsFile(path_ / "rgb.txt") && IsFile(path_ / "depth.txt")) {
      DISCERN_ASSIGN_OR_RETURN(rgb, ReadTumList(path_ / "rgb.txt"));
      DISCERN_ASSIGN_OR_RETURN(depth, ReadTumList(path_ / "depth.txt"));
      pairs = Associate(rgb, depth,
                        static_cast<int64_t>(std::llround(
                            options_.max_time_difference_s * 1e9)));
    } else if (IsFile(path_ / "associations.txt")) {
      const fs::path file = path_ / "associations.txt";
      DISCERN_RETURN_IF_ERROR(ForEachTextLine(
          file, " \t",
          [&](int line_no, const std::vector<absl::string_view>& tok) {
            Stamped a, b;
            if (tok.size() < 4 || !ParseSeconds(tok[0], &a.ns) ||
                !ParseSeconds(tok[2], &b.ns)) {
              return FileError(file, line_no,
                               "expected 't_rgb rgb_path t_depth depth_path'");
            }
            a.path = (path_ / std::string(tok[1])).string();
            b.path = (path_ / std::string(tok[3])).string();
            pairs.emplace_back(rgb.size(), depth.size());
            rgb.push_back(std::move(a));
            depth.push_back(std::move(b));
            return absl::OkStatus();
          }));
    } else {
      return Fail(
          "TUM layout needs rgb.txt and depth.txt (or associations.txt)");
    }
    for (const auto& [i, j] : pairs) {
      SequenceReader::Entry e;
      e.color_path = rgb[i].path;
      e.depth_path = depth[j].path;
      e.timestamp_ns = rgb[i].ns;
      e.frame_id = fs::path(rgb[i].path).stem().string();
      reader_->entries_.push_back(std::move(e));
    }
    reader_->depth_units_per_metre_ = kTumDepthUnitsPerMetre;
    if (std::optional<fs::path> file = FindIntrinsicsFile(path_)) {
      DISCERN_ASSIGN_OR_RETURN(reader_->color_intrinsics_,
                               ReadIntrinsics(file->string()));
    }
    if (IsFile(path_ / "depth_intrinsics.json")) {
      DISCERN_ASSIGN_OR_RETURN(
          reader_->depth_intrinsics_,
          ReadIntrinsics((path_ / "depth_intrinsics.json").string()));
    }
    if (IsFile(path_ / "groundtruth.txt")) {
      DISCERN_ASSIGN_OR_RETURN(std::vector<StampedPose> poses,
                               ReadPoses(path_ / "groundtruth.txt", true));
      std::sort(poses.begin(), poses.end(),
                [](const StampedPose& a, const StampedPose& b) {
                  return a.ns < b.ns;
                });
      const int64_t max_ns = static_cast<int64_t>(
          std::llround(options_.max_time_difference_s * 1e9));
      for (SequenceReader::Entry& e : reader_->entries_) {
        auto it = std::lower_bound(
            poses.begin(), poses.end(), e.timestamp_ns,
            [](const StampedPose& p, int64_t t) { return p.ns < t; });
        const StampedPose* best = nullptr;
        for (auto c : {it, it == poses.begin() ? it : std::prev(it)}) {
          if (c == poses.end()) continue;
          if (best == nullptr || std::abs(c->ns - e.timestamp_ns) <
                                     std::abs(best->ns - e.timestamp_ns))
            best = &*c;
        }
        if (best != nullptr && std::abs(best->ns - e.timestamp_ns) <= max_ns)
          e.pose = best->pose;
      }
      reader_->has_poses_ = true;
    }
    return absl::OkStatus();
  }

  absl::Status LoadGrabberCalibration(const fs::path& dir) {
    std::optional<fs::path> xml = FindGrabberXml(dir);
    if (!xml.has_value()) return absl::OkStatus();
    // The XML stores no size: 1x1 here, the frame's own size is filled in by
    // Read().
    DISCERN_ASSIGN_OR_RETURN(PclGrabberCalibration c,
                             ReadPclGrabberCalibration(xml->string(), 1, 1));
    c.color.width = c.color.height = c.depth.width = c.depth.height = 0;
    reader_->color_intrinsics_ = c.color;
    reader_->depth_intrinsics_ = c.depth;
    reader_->depth_units_per_metre_ = c.depth_units_per_metre;
    return absl::OkStatus();
  }

  absl::Status ScanGrabber(bool tiff) {
    fs::path dir = path_;
    if (IsDir(path_ / (tiff ? "tiff" : "pcd")))
      dir = path_ / (tiff ? "tiff" : "pcd");
    reader_->depth_units_per_metre_ = kMillimetreDepthUnitsPerMetre;
    DISCERN_RETURN_IF_ERROR(LoadGrabberCalibration(dir));
    if (tiff) {
      for (const fs::path& depth : ListFiles(dir, "*_depth.tif*")) {
        const std::string name = depth.filename().string();
        const std::string stem = name.substr(0, name.rfind("_depth"));
        fs::path rgb = dir / (stem + "_rgb" + depth.extension().string());
        if (!IsFile(rgb))
          return Fail(absl::StrCat("no colour image ", rgb.filename().string(),
                                   " for ", name));
        SequenceReader::Entry e;
        e.color_path = rgb.string();
        e.depth_path = depth.string();
        e.frame_id = stem;
        reader_->entries_.push_back(std::move(e));
      }
    } else {
      for (const fs::path& pcd : ListFiles(dir, "*.pcd")) {
        SequenceReader::Entry e;
        e.pcd_path = pcd.string();
        e.frame_id = pcd.stem().string();
        reader_->entries_.push_back(std::move(e));
      }
    }
    if (reader_->entries_.empty()) {
      return Fail(absl::StrCat("no PCL grabber ",
                               tiff ? "*_depth.tiff" : ".pcd", " frames in ",
                               dir.string()));
    }
    AssignTimestamps();
    return absl::OkStatus();
  }

  absl::Status ScanPcdFiles() {
    fs::path dir = path_;
    std::vector<fs::path> files;
    if (HasGlobChars(path_.filename().string())) {
      dir = path_.parent_path();
      files = ListFiles(dir, path_.filename().string());
    } else if (IsFile(path_)) {
      dir = path_.parent_path();
      files = {path_};
    } else {
      files = ListFiles(dir, "*.pcd");
    }
    if (files.empty()) return Fail("no .pcd files");
    for (const fs::path& pcd : files) {
      SequenceReader::Entry e;
      e.pcd_path = pcd.string();
      e.frame_id = pcd.stem().string();
      reader_->entries_.push_back(std::move(e));
    }
    if (std::optional<fs::path> file = FindIntrinsicsFile(dir)) {
      DISCERN_ASSIGN_OR_RETURN(reader_->color_intrinsics_,
                               ReadIntrinsics(file->string()));
    } else {
      DISCERN_RETURN_IF_ERROR(LoadGrabberCalibration(dir));
    }
    AssignTimestamps();
    return absl::OkStatus();
  }

  absl::Status ScanColorDepthPose() {
    const std::vector<fs::path> colors = ListFiles(path_ / "color", "*.png");
    if (colors.empty()) return Fail("color/ holds no .png images");
    for (const fs::path& color : colors) {
      const std::string stem = color.stem().string();
      fs::path depth;
      for (const char* ext : {".pgm", ".png", ".tiff", ".tif"}) {
        if (IsFile(path_ / "depth" / (stem + ext))) {
          depth = path_ / "depth" / (stem + ext);
          break;
        }
      }
      if (depth.empty())
        return Fail(absl::StrCat("no depth image depth/", stem,
                                 ".pgm for color/", stem, ".png"));
      SequenceReader::Entry e;
      e.color_path = color.string();
      e.depth_path = depth.string();
      e.frame_id = stem;
      reader_->entries_.push_back(std::move(e));
    }
    reader_->depth_units_per_metre_ = kMillimetreDepthUnitsPerMetre;
    AssignTimestamps();
    if (IsFile(path_ / "pose.txt")) {
      DISCERN_ASSIGN_OR_RETURN(std::vector<StampedPose> poses,
                               ReadPoses(path_ / "pose.txt", false));
      if (poses.size() != reader_->entries_.size()) {
        return Fail(absl::StrCat("pose.txt has ", poses.size(), " poses for ",
                                 reader_->entries_.size(), " frames"));
      }
      for (size_t i = 0; i < poses.size(); ++i)
        reader_->entries_[i].pose = poses[i].pose;
      reader_->has_poses_ = true;
    }
    if (std::optional<fs::path> file = FindIntrinsicsFile(path_)) {
      DISCERN_ASSIGN_OR_RETURN(reader_->color_intrinsics_,
                               ReadIntrinsics(file->string()));
    }
    return absl::OkStatus();
  }

  // Timestamps from grabber-style names when every frame has one, else i /
  // nominal rate.
  void AssignTimestamps() {
    std::vector<int64_t> stamps;
    for (const SequenceReader::Entry& e : reader_->entries_) {
      std::optional<int64_t> t = GrabberTimestamp(e.frame_id);
      if (!t.has_value()) break;
      stamps.push_back(*t);
    }
    const bool named = stamps.size() == reader_->entries_.size();
    for (size_t i = 0; i < reader_->entries_.size(); ++i) {
      reader_->entries_[i].timestamp_ns =
          named ? stamps[i]
                : static_cast<int64_t>(
                      std::llround(i * 1e9 / options_.nominal_frame_rate_hz));
    }
  }

  fs::path path_;
  SequenceReaderOptions options_;
  std::unique_ptr<SequenceReader> reader_;
};

absl::StatusOr<std::unique_ptr<SequenceReader>> SequenceReader::Create(
    const std::string& path, const SequenceReaderOptions& options) {
  DISCERN_RETURN_IF_ERROR(Validate(options));
  if (path.empty()) return absl::InvalidArgumentError("path: is empty");
  fs::path p(path);
  if (p.filename().empty()) p = p.parent_path();  // trailing slash
  std::error_code ec;
  if (!HasGlobChars(p.filename().string()) && !fs::exists(p, ec)) {
    return absl::NotFoundError(absl::StrCat(path, ": no such file or folder"));
  }
  return SequenceScanner(p, options).Scan();
}

namespace {

CameraIntrinsics Sized(CameraIntrinsics k, int width, int height) {
  if (k.width == 0 || k.height == 0) {
    k.width = width;
    k.height = height;
  }
  return k;
}

}  // namespace

absl::StatusOr<RgbdFrame> SequenceReader::Read(size_t i) const {
  if (i >= entries_.size()) {
    return absl::OutOfRangeError(
        absl::StrCat("frame ", i, " of a sequence of ", entries_.size()));
  }
  const Entry& e = entries_[i];
  RgbdFrame frame;
  if (bag_ != nullptr) {
    DISCERN_ASSIGN_OR_RETURN(frame, ReadBagFrame(e));
  } else if (!e.pcd_path.empty()) {
    DISCERN_ASSIGN_OR_RETURN(PointCloud cloud, ReadPcd(e.pcd_path));
    // As ReadPcdFrame: an organized cloud on its grid; an unorganized one
    // through the sequence's camera when intrinsics were given (options or a
    // file), else through a virtual camera that sees all of it.
    ReadPcdFrameOptions o;
    o.unorganized_in_intrinsics = intrinsics_given_;
    o.intrinsics = *color_intrinsics_;
    if (cloud.IsOrganized()) {
      o.intrinsics = Sized(o.intrinsics, cloud.width, cloud.height);
    } else if (intrinsics_given_ &&
               (o.intrinsics.width == 0 || o.intrinsics.height == 0)) {
      return absl::InvalidArgumentError(absl::StrCat(
          e.pcd_path,
          ": unorganized cloud, and the sequence's intrinsics "
          "state no image size (a PCL grabber XML); give intrinsics with a "
          "width and height"));
    }
    absl::StatusOr<RgbdFrame> f = FrameFromCloud(std::move(cloud), o);
    if (!f.ok())
      return absl::Status(f.status().code(),
                          absl::StrCat(e.pcd_path, ": ", f.status().message()));
    frame = *std::move(f);
  } else {
    DISCERN_ASSIGN_OR_RETURN(cv::Mat rgb, ReadColorImage(e.color_path));
    DISCERN_ASSIGN_OR_RETURN(
        cv::Mat depth, ReadDepthImage(e.depth_path, depth_units_per_metre_));
    frame.color = rgb;
    frame.color_format = ColorFormat::kRgb8;
    frame.color_intrinsics = Sized(*color_intrinsics_, rgb.cols, rgb.rows);
    frame.range_kind = RangeKind::kDepthImage;
    frame.depth = depth;
    frame.range_intrinsics = Sized(*depth_intrinsics_, depth.cols, depth.rows);
  }
  frame.frame_id = e.frame_id;
  frame.timestamp_ns = e.timestamp_ns;
  if (absl::Status s = Validate(frame); !s.ok()) {
    return absl::InvalidArgumentError(
        absl::StrCat("frame ", i, " (", e.frame_id, "): ", s.message()));
  }
  return frame;
}

absl::StatusOr<Eigen::Isometry3d> SequenceReader::Pose(size_t i) const {
  if (i >= entries_.size()) {
    return absl::OutOfRangeError(
        absl::StrCat("frame ", i, " of a sequence of ", entries_.size()));
  }
  if (!entries_[i].pose.has_value())
    return absl::NotFoundError(absl::StrCat("frame ", i, " has no pose"));
  return *entries_[i].pose;
}

// ---- Writer ----

namespace {

bool IsPlainName(const std::string& s) {
  if (s.empty() || s.size() > 200 || s[0] == '.') return false;
  return std::all_of(s.begin(), s.end(), [](char c) {
    return absl::ascii_isalnum(c) || c == '_' || c == '-' || c == '.';
  });
}

bool SameIntrinsics(const CameraIntrinsics& a, const CameraIntrinsics& b) {
  return a.width == b.width && a.height == b.height && a.fx == b.fx &&
         a.fy == b.fy && a.cx == b.cx && a.cy == b.cy &&
         a.distortion == b.distortion;
}

absl::StatusOr<cv::Mat> DepthOf(const RgbdFrame& f) {
  if (f.range_kind == RangeKind::kDepthImage) return f.depth;
  if (f.range_kind == RangeKind::kPoints && f.points.IsOrganized() &&
      f.range_intrinsics.width == f.points.width &&
      f.range_intrinsics.height == f.points.height) {
    cv::Mat depth(f.points.height, f.points.width, CV_32FC1, cv::Scalar(0));
    for (int y = 0; y < f.points.height; ++y) {
      for (int x = 0; x < f.points.width; ++x) {
        const Eigen::Vector3f& p = f.points.at(x, y);
        if (IsValidPoint(p) && p.z() > 0) depth.at<float>(y, x) = p.z();
      }
    }
    return depth;
  }
  return absl::InvalidArgumentError(
      "range: the TUM layout needs a depth image, or organized points with "
      "range_intrinsics of their grid");
}

}  // namespace

absl::Status WriteTumSequence(const std::string& dir,
                              const std::vector<RgbdFrame>& frames) {
  // Check everything before writing anything.
  std::vector<std::string> names;
  std::set<std::string> used;
  for (size_t i = 0; i < frames.size(); ++i) {
    const RgbdFrame& f = frames[i];
    auto fail = [&](absl::string_view reason) {
      return absl::InvalidArgumentError(
          absl::StrCat("frames[", i, "]: ", reason));
    };
    if (absl::Status s = Validate(f); !s.ok()) return fail(s.message());
    if (f.range_kind == RangeKind::kNone) return fail("range: has no depth");
    if (!f.range_to_color.isApprox(Eigen::Isometry3d::Identity(), 1e-9)) {
      return fail(
          "range_to_color: the TUM layout is registered, the transform must be "
          "identity");
    }
    if (f.timestamp_ns < 0) return fail("timestamp_ns: must be >= 0");
    if (i > 0 && f.timestamp_ns <= frames[i - 1].timestamp_ns)
      return fail("timestamp_ns: must increase strictly");
    if (i > 0 &&
        (!SameIntrinsics(f.color_intrinsics, frames[0].color_intrinsics) ||
         !SameIntrinsics(f.range_intrinsics, frames[0].range_intrinsics))) {
      return fail(
          "intrinsics: differ from frames[0]; a TUM folder has one camera");
    }
    std::string name = IsPlainName(f.frame_id) && !used.count(f.frame_id)
                           ? f.frame_id
                           : FormatSeconds(f.timestamp_ns);
    if (used.count(name))
      return fail(absl::StrCat("frame name '", name, "' is used twice"));
    used.insert(name);
    names.push_back(name);
  }
  std::error_code ec;
  fs::create_directories(fs::path(dir) / "rgb", ec);
  fs::create_directories(fs::path(dir) / "depth", ec);
  if (ec || !IsDir(fs::path(dir) / "depth")) {
    return absl::InvalidArgumentError(
        absl::StrCat(dir, ": cannot create rgb/ and depth/: ", ec.message()));
  }
  std::string rgb_txt = "# color images\n# timestamp filename\n";
  std::string depth_txt =
      "# depth maps (16-bit PNG, 5000 per metre)\n# timestamp filename\n";
  std::string assoc_txt;
  for (size_t i = 0; i < frames.size(); ++i) {
    const RgbdFrame& f = frames[i];
    const std::string rgb_rel = "rgb/" + names[i] + ".png",
                      depth_rel = "depth/" + names[i] + ".png";
    DISCERN_RETURN_IF_ERROR(
        WritePng((fs::path(dir) / rgb_rel).string(), ColorAsRgb(f)));
    DISCERN_ASSIGN_OR_RETURN(cv::Mat depth, DepthOf(f));
    if (absl::Status s = WriteDepthPng((fs::path(dir) / depth_rel).string(),
                                       depth, kTumDepthUnitsPerMetre);
        !s.ok()) {
      return absl::Status(s.code(),
                          absl::StrCat("frames[", i, "]: ", s.message()));
    }
    const std::string t = FormatSeconds(f.timestamp_ns);
    absl::StrAppend(&rgb_txt, t, " ", rgb_rel, "\n");
    absl::StrAppend(&depth_txt, t, " ", depth_rel, "\n");
    absl::StrAppend(&assoc_txt, t, " ", rgb_rel, " ", t, " ", depth_rel, "\n");
  }
  DISCERN_RETURN_IF_ERROR(
      WriteFileBytes((fs::path(dir) / "rgb.txt").string(), rgb_txt));
  DISCERN_RETURN_IF_ERROR(
      WriteFileBytes((fs::path(dir) / "depth.txt").string(), depth_txt));
  DISCERN_RETURN_IF_ERROR(
      WriteFileBytes((fs::path(dir) / "associations.txt").string(), assoc_txt));
  if (!frames.empty()) {
    DISCERN_RETURN_IF_ERROR(
        WriteIntrinsicsJson((fs::path(dir) / "intrinsics.json").string(),
                            frames[0].color_intrinsics));
    if (!SameIntrinsics(frames[0].color_intrinsics,
                        frames[0].range_intrinsics)) {
      DISCERN_RETURN_IF_ERROR(WriteIntrinsicsJson(
          (fs::path(dir) / "depth_intrinsics.json").string(),
          frames[0].range_intrinsics));
    }
  }
  return absl::OkStatus();
}

}  // namespace discern::io
