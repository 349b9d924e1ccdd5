// The client's per-frame output costs at 640x480 (docs/client.md has the
// figures): COCO RLE encoding and decoding of a structure mask, the contract
// JSON of a frame, the label image, the overlay, and the wire form of a frame
// (raw bytes vs PNG).

#include "benchmark/benchmark.h"
#include "client/label_image.h"
#include "client/overlay.h"
#include "client/proto_convert.h"
#include "client/result_json.h"
#include "client/rle.h"
#include "core/synth/scene_generator.h"

namespace discern::client {
namespace {

// A circle of radius 60 px in a 160x160 box.
Structure Blob(int rank, int x, int y) {
  Structure s;
  s.rank = rank;
  s.box = {x, y, x + 159, y + 159};
  s.mask = cv::Mat(160, 160, CV_8UC1, cv::Scalar(0));
  for (int r = 0; r < 160; ++r) {
    for (int c = 0; c < 160; ++c) {
      if ((r - 80) * (r - 80) + (c - 80) * (c - 80) <= 60 * 60)
        s.mask.at<uint8_t>(r, c) = 255;
    }
  }
  s.features = {
      {"appearance", 0.5}, {"self_continuity", 0.25}, {"concavity", 0.125}};
  return s;
}

FrameResult ManyStructures(int n) {
  FrameResult r;
  r.frame_id = "bench";
  r.image_width = 640;
  r.image_height = 480;
  for (int i = 0; i < n; ++i)
    r.structures.push_back(Blob(i, (i * 37) % 480, (i * 53) % 320));
  return r;
}

void BM_EncodeBoxMaskRle(benchmark::State& state) {
  const Structure s = Blob(0, 200, 150);
  for (auto _ : state)
    benchmark::DoNotOptimize(EncodeBoxMaskRle(s.mask, s.box, 640, 480));
}
BENCHMARK(BM_EncodeBoxMaskRle)->Unit(benchmark::kMicrosecond);

void BM_DecodeRle(benchmark::State& state) {
  const Structure s = Blob(0, 200, 150);
  const CocoRle rle = *EncodeBoxMaskRle(s.mask, s.box, 640, 480);
  for (auto _ : state) benchmark::DoNotOptimize(DecodeRle(rle));
}
BENCHMARK(BM_DecodeRle)->Unit(benchmark::kMicrosecond);

void BM_FrameResultToJson(benchmark::State& state) {
  const FrameResult r = ManyStructures(static_cast<int>(state.range(0)));
  for (auto _ : state) {
    absl::StatusOr<nlohmann::json> j = FrameResultToJson(r);
    benchmark::DoNotOptimize(j->dump(1));
  }
}
BENCHMARK(BM_FrameResultToJson)
    ->Arg(20)
    ->Arg(200)
    ->Unit(benchmark::kMillisecond);

void BM_PaintLabelImage(benchmark::State& state) {
  const FrameResult r = ManyStructures(200);
  for (auto _ : state)
    benchmark::DoNotOptimize(PaintLabelImage(r.structures, 640, 480));
}
BENCHMARK(BM_PaintLabelImage)->Unit(benchmark::kMillisecond);

void BM_DrawOverlay(benchmark::State& state) {
  const FrameResult r = ManyStructures(200);
  const cv::Mat rgb(480, 640, CV_8UC3, cv::Scalar(90, 120, 150));
  for (auto _ : state) benchmark::DoNotOptimize(DrawOverlay(rgb, r));
}
BENCHMARK(BM_DrawOverlay)->Unit(benchmark::kMillisecond);

void BM_FrameToProto(benchmark::State& state) {
  const synth::SyntheticScene scene = *synth::GenerateScene({.seed = 3});
  const WireOptions options{.encode_png = state.range(0) != 0};
  size_t bytes = 0;
  for (auto _ : state) {
    absl::StatusOr<v1::Frame> wire = FrameToProto(scene.frame, options);
    bytes = wire->ByteSizeLong();
    benchmark::DoNotOptimize(bytes);
  }
  state.counters["wire_bytes"] = static_cast<double>(bytes);
}
BENCHMARK(BM_FrameToProto)->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace discern::client

BENCHMARK_MAIN();
