// Median times of the core/io readers and codecs on the shared data
// (DISCERN_DATA_DIR): an mOSD scene (binary_compressed PCD, 640x480), a
// float-rgb PCD, TUM colour / depth PNG decoding, and PNG encoding of a 640x480
// frame. Run:
//   build/tests/bench/io_bench --benchmark_repetitions=9
//   --benchmark_report_aggregates_only=true

#include <cstdlib>
#include <filesystem>
#include <string>

#include "benchmark/benchmark.h"
#include "core/io/image_io.h"
#include "core/io/mosd.h"
#include "core/io/pcd_io.h"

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

}  // namespace
}  // namespace discern::io

BENCHMARK_MAIN();
