// Median times of the core/io readers and codecs on the shared data
// (DISCERN_DATA_DIR): an mOSD scene (binary_compressed PCD, 640x480), a
// float-rgb PCD, TUM colour / depth PNG decoding, PNG encoding of a 640x480
// frame, and a 30-frame 640x480 ROS 2 recording (MCAP of rgb8 + 16UC1
// sensor_msgs/Image and CameraInfo in CDR, chunks uncompressed as rosbag2
// writes them by default, and zstd): opening it, and reading + decoding one
// frame (the target is < 3 ms a frame, to play 30 Hz with room to spare). Run:
//   build/tests/bench/io_bench --benchmark_repetitions=9
//   --benchmark_report_aggregates_only=true

#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <map>
#include <string>

#include "absl/strings/str_cat.h"
#include "benchmark/benchmark.h"
#include "core/io/image_io.h"
#include "core/io/mcap_writer.h"
#include "core/io/mosd.h"
#include "core/io/pcd_io.h"
#include "core/io/sequence.h"

namespace discern::io {
namespace {

// The path of `relative` in the data folder, or empty.
std::string DataPath(const std::string& relative) {
  const char* dir = std::getenv("DISCERN_DATA_DIR");
  if (dir == nullptr) return "";
  const std::string path = std::string(dir) + "/" + relative;
  return std::filesystem::exists(path) ? path : "";
}

void BM_ReadMosdScene(benchmark::State& state) {
  const std::string path = DataPath("mosd/learn/learn20.pcd");
  if (path.empty())
    return state.SkipWithError(
        "set DISCERN_DATA_DIR (needs mosd/learn/learn20.pcd)");
  for (auto _ : state) {
    absl::StatusOr<MosdScene> scene = ReadMosdScene(path);
    if (!scene.ok())
      return state.SkipWithError(std::string(scene.status().message()).c_str());
    benchmark::DoNotOptimize(scene->num_objects);
  }
}
BENCHMARK(BM_ReadMosdScene)->Unit(benchmark::kMillisecond);

void BM_ReadPcdFloatRgb(benchmark::State& state) {
  const std::string path = DataPath("pcl/office1.pcd");
  if (path.empty())
    return state.SkipWithError("set DISCERN_DATA_DIR (needs pcl/office1.pcd)");
  for (auto _ : state) {
    absl::StatusOr<PointCloud> cloud = ReadPcd(path);
    if (!cloud.ok())
      return state.SkipWithError(std::string(cloud.status().message()).c_str());
    benchmark::DoNotOptimize(cloud->points.data());
  }
}
BENCHMARK(BM_ReadPcdFloatRgb)->Unit(benchmark::kMillisecond);

void BM_DecodeColorPng(benchmark::State& state) {
  const std::string path = DataPath("tum/1.png");
  if (path.empty())
    return state.SkipWithError("set DISCERN_DATA_DIR (needs tum/1.png)");
  absl::StatusOr<std::string> bytes = ReadFileBytes(path);
  if (!bytes.ok()) return state.SkipWithError("unreadable");
  for (auto _ : state) {
    absl::StatusOr<cv::Mat> rgb = DecodeColorImage(*bytes);
    if (!rgb.ok())
      return state.SkipWithError(std::string(rgb.status().message()).c_str());
    benchmark::DoNotOptimize(rgb->data);
  }
  state.SetBytesProcessed(
      static_cast<int64_t>(state.iterations() * bytes->size()));
}
BENCHMARK(BM_DecodeColorPng)->Unit(benchmark::kMillisecond);

void BM_DecodeDepthPng(benchmark::State& state) {
  const std::string path = DataPath("tum/1_depth.png");
  if (path.empty())
    return state.SkipWithError("set DISCERN_DATA_DIR (needs tum/1_depth.png)");
  absl::StatusOr<std::string> bytes = ReadFileBytes(path);
  if (!bytes.ok()) return state.SkipWithError("unreadable");
  for (auto _ : state) {
    absl::StatusOr<cv::Mat> depth =
        DecodeDepthImage(*bytes, kTumDepthUnitsPerMetre);
    if (!depth.ok())
      return state.SkipWithError(std::string(depth.status().message()).c_str());
    benchmark::DoNotOptimize(depth->data);
  }
}
BENCHMARK(BM_DecodeDepthPng)->Unit(benchmark::kMillisecond);

void BM_EncodePngs(benchmark::State& state) {
  const std::string color_path = DataPath("tum/1.png"),
                    depth_path = DataPath("tum/1_depth.png");
  if (color_path.empty() || depth_path.empty())
    return state.SkipWithError("set DISCERN_DATA_DIR (needs tum/)");
  absl::StatusOr<cv::Mat> rgb = ReadColorImage(color_path);
  absl::StatusOr<cv::Mat> depth =
      ReadDepthImage(depth_path, kTumDepthUnitsPerMetre);
  if (!rgb.ok() || !depth.ok()) return state.SkipWithError("unreadable");
  for (auto _ : state) {
    absl::StatusOr<std::string> a = EncodePng(*rgb);
    absl::StatusOr<std::string> b =
        EncodeDepthPng(*depth, kTumDepthUnitsPerMetre);
    if (!a.ok() || !b.ok()) return state.SkipWithError("encode failed");
    benchmark::DoNotOptimize(a->data());
    benchmark::DoNotOptimize(b->data());
  }
}
BENCHMARK(BM_EncodePngs)->Unit(benchmark::kMillisecond);

// ROS 2 CDR (little endian) of the fields the recording needs.
class Cdr {
 public:
  Cdr() : bytes_("\x00\x01\x00\x00", 4) {}
  Cdr& U8(uint8_t v) { return Raw(&v, 1, 1); }
  Cdr& U32(uint32_t v) { return Raw(&v, 4, 4); }
  Cdr& I32(int32_t v) { return Raw(&v, 4, 4); }
  Cdr& F64(double v) { return Raw(&v, 8, 8); }
  Cdr& Str(const std::string& v) {
    U32(static_cast<uint32_t>(v.size() + 1));
    bytes_.append(v);
    bytes_.push_back('\0');
    return *this;
  }
  Cdr& Bytes(const void* data, size_t n) {
    U32(static_cast<uint32_t>(n));
    bytes_.append(static_cast<const char*>(data), n);
    return *this;
  }
  Cdr& Header(int64_t ns, const std::string& frame) {
    return I32(static_cast<int32_t>(ns / 1000000000))
        .U32(static_cast<uint32_t>(ns % 1000000000))
        .Str(frame);
  }
  const std::string& bytes() const { return bytes_; }

 private:
  Cdr& Raw(const void* v, size_t n, size_t align) {
    while ((bytes_.size() - 4) % align != 0) bytes_.push_back('\0');
    bytes_.append(static_cast<const char*>(v), n);  // little-endian host
    return *this;
  }
  std::string bytes_;
};

std::string ImageMessage(int64_t ns, const cv::Mat& image,
                         const std::string& encoding) {
  const uint32_t step = static_cast<uint32_t>(image.cols * image.elemSize());
  Cdr c;
  c.Header(ns, "camera_color_optical_frame")
      .U32(image.rows)
      .U32(image.cols)
      .Str(encoding)
      .U8(0)
      .U32(step)
      .Bytes(image.data, step * image.rows);
  return c.bytes();
}

std::string CameraInfoMessage(int64_t ns) {
  Cdr c;
  c.Header(ns, "camera_color_optical_frame")
      .U32(480)
      .U32(640)
      .Str("plumb_bob")
      .U32(5);
  for (int i = 0; i < 5; ++i) c.F64(0.0);
  for (double v : {520.9, 0.0, 325.1, 0.0, 521.0, 249.7, 0.0, 0.0, 1.0})
    c.F64(v);
  for (double v : {1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0}) c.F64(v);
  for (double v :
       {520.9, 0.0, 325.1, 0.0, 0.0, 521.0, 249.7, 0.0, 0.0, 0.0, 1.0, 0.0})
    c.F64(v);
  c.U32(0).U32(0).U32(0).U32(0).U32(0).U32(0).U8(0);
  return c.bytes();
}

// The 30-frame recording (the two TUM freiburg2 frames alternating), written
// once per compression into the temp folder; "" when the data is missing.
std::string Recording30(const std::string& compression) {
  // Removed at exit.
  static struct Paths : std::map<std::string, std::string> {
    ~Paths() {
      for (const auto& [c, p] : *this) std::filesystem::remove(p);
    }
  } paths;
  if (paths.count(compression)) return paths[compression];
  const std::string dir = DataPath("tum");
  if (dir.empty()) return "";
  cv::Mat rgb[2], depth_mm[2];
  for (int i = 0; i < 2; ++i) {
    absl::StatusOr<cv::Mat> c =
        ReadColorImage(absl::StrCat(dir, "/", i + 1, ".png"));
    absl::StatusOr<cv::Mat> d = ReadDepthImage(
        absl::StrCat(dir, "/", i + 1, "_depth.png"), kTumDepthUnitsPerMetre);
    if (!c.ok() || !d.ok()) return "";
    rgb[i] = *c;
    d->convertTo(depth_mm[i], CV_16UC1, 1000.0);
  }
  const std::string path =
      (std::filesystem::temp_directory_path() /
       absl::StrCat("discern_io_bench_", getpid(), "_",
                    compression.empty() ? "none" : compression, ".mcap"))
          .string();
  absl::StatusOr<std::unique_ptr<McapWriter>> w = McapWriter::Create(
      path,
      {.profile = "ros2", .compression = compression, .chunk_bytes = 4 << 20});
  if (!w.ok()) return "";
  auto schema = [&](const char* name) {
    return *(*w)->AddSchema(name, "ros2msg", "");
  };
  const uint16_t image = schema("sensor_msgs/msg/Image"),
                 info = schema("sensor_msgs/msg/CameraInfo");
  const uint16_t color_ch =
      *(*w)->AddChannel("/camera/color/image_raw", "cdr", image);
  const uint16_t depth_ch = *(*w)->AddChannel(
      "/camera/aligned_depth_to_color/image_raw", "cdr", image);
  const uint16_t info_ch =
      *(*w)->AddChannel("/camera/color/camera_info", "cdr", info);
  const int64_t t0 = 1700000000000000000;
  for (int i = 0; i < 30; ++i) {
    const int64_t ns = t0 + i * 33333333;
    if (!(*w)->Write(info_ch, ns, ns, CameraInfoMessage(ns)).ok() ||
        !(*w)->Write(color_ch, ns, ns, ImageMessage(ns, rgb[i % 2], "rgb8"))
             .ok() ||
        !(*w)->Write(depth_ch, ns + 2000000, ns + 2000000,
                     ImageMessage(ns + 2000000, depth_mm[i % 2], "16UC1"))
             .ok()) {
      return "";
    }
  }
  if (!(*w)->Close().ok()) return "";
  paths[compression] = path;
  return path;
}

void BM_OpenMcapRecording(benchmark::State& state,
                          const std::string& compression) {
  const std::string path = Recording30(compression);
  if (path.empty())
    return state.SkipWithError("set DISCERN_DATA_DIR (needs tum/)");
  for (auto _ : state) {
    absl::StatusOr<std::unique_ptr<SequenceReader>> seq =
        SequenceReader::Create(path);
    if (!seq.ok() || (*seq)->size() != 30)
      return state.SkipWithError("the recording does not open to 30 frames");
    benchmark::DoNotOptimize((*seq)->size());
  }
}
BENCHMARK_CAPTURE(BM_OpenMcapRecording, uncompressed, "")
    ->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_OpenMcapRecording, zstd, "zstd")
    ->Unit(benchmark::kMillisecond);

// One frame (colour + depth, read and decoded into an RgbdFrame), cycling
// through the 30.
void BM_ReadMcapFrame(benchmark::State& state, const std::string& compression) {
  const std::string path = Recording30(compression);
  if (path.empty())
    return state.SkipWithError("set DISCERN_DATA_DIR (needs tum/)");
  absl::StatusOr<std::unique_ptr<SequenceReader>> seq =
      SequenceReader::Create(path);
  if (!seq.ok() || (*seq)->size() != 30)
    return state.SkipWithError("the recording does not open to 30 frames");
  size_t i = 0;
  for (auto _ : state) {
    absl::StatusOr<RgbdFrame> f = (*seq)->Read(i);
    if (!f.ok())
      return state.SkipWithError(std::string(f.status().message()).c_str());
    benchmark::DoNotOptimize(f->depth.data);
    i = (i + 1) % 30;
  }
}
BENCHMARK_CAPTURE(BM_ReadMcapFrame, uncompressed, "")
    ->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_ReadMcapFrame, zstd, "zstd")
    ->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace discern::io

BENCHMARK_MAIN();
