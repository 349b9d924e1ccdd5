// File: tests/testing/node_recordings.h
//
// Robot recordings of known frames written by implementations that are not
// discern's: tests/node/write_recordings.js (MCAP with @mcap/core, CDR with
// @foxglove/rosmsg2-serialization and @foxglove/cdr, .db3 with sql.js). The
// frames are handed over as raw pixels, so the recording holds exactly them.
//
//   const std::string node = FindNode();  // "" when node is not installed
//   std::string error = WriteNodeRecordings(node, dir, frames, {{"run.mcap",
//   "zstd_raw"}});
//
// Variants: see write_recordings.js. ReadMcapWithNode reads an MCAP file back
// with @mcap/core (tests/node/read_mcap.js). Needs DISCERN_NODE_TESTS_DIR (the
// tests/node folder) defined by the test target.

#ifndef DISCERN_TESTS_TESTING_NODE_RECORDINGS_H_
#define DISCERN_TESTS_TESTING_NODE_RECORDINGS_H_

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_split.h"
#include "core/common/rgbd_frame.h"
#include "core/io/image_io.h"
#include "nlohmann/json.hpp"

namespace discern::testing {

// $DISCERN_NODE, else `node` on PATH, else "".
inline std::string FindNode() {
  if (const char* env = std::getenv("DISCERN_NODE");
      env != nullptr && *env != '\0')
    return env;
  const char* path = std::getenv("PATH");
  for (absl::string_view dir :
       absl::StrSplit(path != nullptr ? path : "", ':')) {
    const std::filesystem::path node =
        std::filesystem::path(std::string(dir)) / "node";
    std::error_code ec;
    if (!dir.empty() && std::filesystem::is_regular_file(node, ec))
      return node.string();
  }
  return "";
}

inline std::string ReadWholeFile(const std::filesystem::path& p) {
  std::ifstream in(p, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), {});
}

inline void WriteWholeFile(const std::filesystem::path& p,
                           std::string_view bytes) {
  std::ofstream(p, std::ios::binary)
      .write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
}

// Writes the frames (colour, depth as float metres, PNGs, back-projected
// points) and spec.json naming `outputs` (path relative to `dir`, variant)
// into `dir`. The frames need depth images and one camera. Returns "" or what
// failed.
inline std::string WriteFrameSpec(
    const std::filesystem::path& dir, const std::vector<RgbdFrame>& frames,
    const std::vector<std::pair<std::string, std::string>>& outputs) {
  if (frames.empty()) return "no frames";
  nlohmann::json spec;
  const RgbdFrame& f0 = frames.front();
  spec["width"] = f0.color.cols;
  spec["height"] = f0.color.rows;
  const CameraIntrinsics& ck = f0.color_intrinsics;
  const CameraIntrinsics& dk = f0.range_intrinsics;
  spec["color_k"] = {ck.fx, ck.fy, ck.cx, ck.cy};
  spec["depth_k"] = {dk.fx, dk.fy, dk.cx, dk.cy};
  for (size_t i = 0; i < frames.size(); ++i) {
    const RgbdFrame& f = frames[i];
    if (f.range_kind != RangeKind::kDepthImage || !f.depth.isContinuous())
      return "frames need depth images";
    const std::string n = absl::StrCat("f", i);
    const cv::Mat rgb = ColorAsRgb(f).clone();
    WriteWholeFile(dir / (n + ".rgb"),
                   std::string_view(reinterpret_cast<const char*>(rgb.data),
                                    rgb.total() * 3));
    WriteWholeFile(dir / (n + ".f32"),
                   std::string_view(reinterpret_cast<const char*>(f.depth.data),
                                    f.depth.total() * 4));
    absl::StatusOr<std::string> png = io::EncodePng(rgb);
    absl::StatusOr<std::string> mm = io::EncodeDepthPng(f.depth, 1000.0);
    if (!png.ok() || !mm.ok()) return "cannot encode the frame's PNGs";
    WriteWholeFile(dir / (n + ".png"), *png);
    WriteWholeFile(dir / (n + "_mm.png"), *mm);
    std::vector<float> xyz;
    xyz.reserve(f.depth.total() * 3);
    for (int y = 0; y < f.depth.rows; ++y) {
      for (int x = 0; x < f.depth.cols; ++x) {
        const float z = f.depth.at<float>(y, x);
        const Eigen::Vector3d p =
            f.range_intrinsics.BackProject(Eigen::Vector2d(x, y), z);
        for (int k = 0; k < 3; ++k)
          xyz.push_back(z > 0 ? static_cast<float>(p[k]) : NAN);
      }
    }
    WriteWholeFile(dir / (n + ".xyz"),
                   std::string_view(reinterpret_cast<const char*>(xyz.data()),
                                    xyz.size() * sizeof(float)));
    spec["frames"].push_back({{"stamp_ns", absl::StrCat(f.timestamp_ns)},
                              {"rgb", n + ".rgb"},
                              {"depth_m", n + ".f32"},
                              {"rgb_png", n + ".png"},
                              {"depth_mm_png", n + "_mm.png"},
                              {"xyz", n + ".xyz"}});
  }
  for (const auto& [path, variant] : outputs)
    spec["outputs"].push_back({{"path", path}, {"variant", variant}});
  WriteWholeFile(dir / "spec.json", spec.dump());
  return "";
}

// Runs `program script dir/spec.json`; returns "" or its error output.
inline std::string RunSpecWriter(const std::string& program,
                                 const std::string& script,
                                 const std::filesystem::path& dir) {
  const std::string cmd = absl::StrCat("'", program, "' '", script, "' '",
                                       (dir / "spec.json").string(), "' 2>'",
                                       (dir / "writer.log").string(), "'");
  if (std::system(cmd.c_str()) != 0) {
    return absl::StrCat(
        script, " failed (scripts/install_deps.sh installs its packages):\n",
        ReadWholeFile(dir / "writer.log"));
  }
  return "";
}

// The frames (WriteFrameSpec) written as `outputs` by tests/node's writer.
inline std::string WriteNodeRecordings(
    const std::string& node, const std::filesystem::path& dir,
    const std::vector<RgbdFrame>& frames,
    const std::vector<std::pair<std::string, std::string>>& outputs) {
  if (std::string e = WriteFrameSpec(dir, frames, outputs); !e.empty())
    return e;
  return RunSpecWriter(
      node, absl::StrCat(DISCERN_NODE_TESTS_DIR, "/write_recordings.js"), dir);
}

// Debian's python3 when it has python3-rosbag (the ROS 1 reference
// implementation), else "".
inline std::string FindRosbagPython() {
  if (std::system("/usr/bin/python3 -c 'import rosbag, sensor_msgs.msg, "
                  "tf2_msgs.msg' >/dev/null 2>&1") != 0)
    return "";
  return "/usr/bin/python3";
}

// The frames written as ROS 1 `outputs` by tests/python/write_ros1_bags.py
// (python3-rosbag).
inline std::string WriteRos1Bags(
    const std::string& python, const std::filesystem::path& dir,
    const std::vector<RgbdFrame>& frames,
    const std::vector<std::pair<std::string, std::string>>& outputs) {
  if (std::string e = WriteFrameSpec(dir, frames, outputs); !e.empty())
    return e;
  return RunSpecWriter(
      python,
      absl::StrCat(DISCERN_NODE_TESTS_DIR, "/../python/write_ros1_bags.py"),
      dir);
}

// What @mcap/core reads in the MCAP file `path` (tests/node/read_mcap.js's
// JSON) into `json`; returns "" or what failed.
inline std::string ReadMcapWithNode(const std::string& node,
                                    const std::filesystem::path& path,
                                    nlohmann::json* json) {
  const std::filesystem::path out = path.string() + ".read.json",
                              log = path.string() + ".read.log";
  const std::string cmd = absl::StrCat(
      "'", node, "' '", DISCERN_NODE_TESTS_DIR, "/read_mcap.js' '",
      path.string(), "' >'", out.string(), "' 2>'", log.string(), "'");
  const int rc = std::system(cmd.c_str());
  const std::string text = ReadWholeFile(out), errors = ReadWholeFile(log);
  std::filesystem::remove(out);
  std::filesystem::remove(log);
  if (rc != 0)
    return absl::StrCat("@mcap/core cannot read ", path.string(), ":\n",
                        errors);
  *json = nlohmann::json::parse(text, nullptr, /*allow_exceptions=*/false);
  if (json->is_discarded())
    return absl::StrCat("read_mcap.js printed no JSON: ", text);
  return "";
}

}  // namespace discern::testing

#endif  // DISCERN_TESTS_TESTING_NODE_RECORDINGS_H_
