// Recognition speed: one 640x480 frame (a registered object pasted into
// clutter) against 10 and 100 registered models; SIFT extraction alone; adding
// one model to an index of N; the store's Add (one fsync'ed transaction) and
// loading every model.
//
//   recognition_bench --benchmark_repetitions=5
//   --benchmark_report_aggregates_only=true

#include <unistd.h>

#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "benchmark/benchmark.h"
#include "core/recognition/object_model.h"
#include "core/recognition/recognizer.h"
#include "core/store/model_store.h"
#include "tests/core/recognition/synthetic_scenes.h"

namespace discern::recognition {
namespace {

ObjectModel MakeModel(int i) {
  const cv::Mat tex = testing::Texture({240, 180}, 1000 + i, 40);
  absl::StatusOr<ObjectModel> m =
      BuildModel("object" + std::to_string(i), {TrainingImage{.image = tex}});
  if (!m.ok()) std::abort();
  m->id = i + 1;
  return *std::move(m);
}

const std::vector<ObjectModel>& Models() {
  static const auto* models = [] {
    auto* v = new std::vector<ObjectModel>;
    for (int i = 0; i < 100; ++i) v->push_back(MakeModel(i));
    return v;
  }();
  return *models;
}

RgbdFrame SceneFrame() {
  const cv::Mat background = testing::Texture({640, 480}, 424242, 120);
  const testing::SyntheticScene scene = testing::PasteObject(
      testing::Texture({240, 180}, 1000 + 3, 40), background, 99);
  RgbdFrame frame;
  frame.color = scene.frame_rgb;
  frame.color_format = ColorFormat::kRgb8;
  frame.color_intrinsics = KinectIntrinsics();
  return frame;
}

// range(0) models; range(1) = 1 for Lowe's doubled first octave (the default),
// 0 for the undoubled pyramid.
void BM_Recognize(benchmark::State& state) {
  RecognizeOptions options;
  options.sift.double_image = state.range(1) != 0;
  auto recognizer = *Recognizer::Create();
  int keypoints = 0;
  for (int i = 0; i < state.range(0); ++i) {
    if (!recognizer->AddModel(Models()[i]).ok()) std::abort();
    keypoints += Models()[i].KeypointCount();
  }
  const RgbdFrame frame = SceneFrame();
  size_t found = 0;
  for (auto _ : state) {
    absl::StatusOr<std::vector<Detection>> d =
        recognizer->Recognize(frame, options);
    if (!d.ok()) std::abort();
    found = d->size();
    benchmark::DoNotOptimize(d);
  }
  state.counters["models"] = static_cast<double>(state.range(0));
  state.counters["db_keypoints"] = keypoints;
  state.counters["segments"] = recognizer->SegmentCount();
  state.counters["detections"] = static_cast<double>(found);
}
BENCHMARK(BM_Recognize)
    ->ArgsProduct({{10, 100}, {1, 0}})
    ->ArgNames({"models", "double_image"})
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();

void BM_SiftOnly(benchmark::State& state) {
  const RgbdFrame frame = SceneFrame();
  const cv::Mat gray = ColorAsGray(frame);
  SiftOptions options;
  options.double_image = state.range(0) != 0;
  size_t n = 0;
  for (auto _ : state) {
    absl::StatusOr<SiftFeatures> f = ExtractSift(gray, cv::Mat(), options);
    if (!f.ok()) std::abort();
    n = f->keypoints.size();
  }
  state.counters["keypoints"] = static_cast<double>(n);
}
BENCHMARK(BM_SiftOnly)
    ->Arg(1)
    ->Arg(0)
    ->ArgName("double_image")
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();

// Adding one model to an index that already holds N (includes the Bentley-Saxe
// merges it triggers).
void BM_AddModel(benchmark::State& state) {
  const int n = static_cast<int>(state.range(0));
  for (auto _ : state) {
    state.PauseTiming();
    auto recognizer = *Recognizer::Create();
    for (int i = 0; i < n; ++i) {
      if (!recognizer->AddModel(Models()[i]).ok()) std::abort();
    }
    state.ResumeTiming();
    if (!recognizer->AddModel(Models()[n]).ok()) std::abort();
  }
}
BENCHMARK(BM_AddModel)
    ->Arg(10)
    ->Arg(99)
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime()
    ->Iterations(5);

void BM_StoreAdd(benchmark::State& state) {
  const auto path = std::filesystem::temp_directory_path() /
                    ("discern_bench_" + std::to_string(getpid()) + ".db");
  {
    auto store = *store::ModelStore::Open(path.string());
    int i = 0;
    for (auto _ : state) {
      ObjectModel m = Models()[i % 100];
      m.label = "bench" + std::to_string(i++);
      if (!store->Add(m).ok()) std::abort();
    }
  }
  std::filesystem::remove(path);
  std::filesystem::remove(path.string() + "-wal");
  std::filesystem::remove(path.string() + "-shm");
}
BENCHMARK(BM_StoreAdd)->Unit(benchmark::kMillisecond)->UseRealTime();

void BM_StoreLoadAll(benchmark::State& state) {
  const auto path = std::filesystem::temp_directory_path() /
                    ("discern_bench_all_" + std::to_string(getpid()) + ".db");
  {
    auto store = *store::ModelStore::Open(path.string());
    for (int i = 0; i < 100; ++i) {
      if (!store->Add(Models()[i]).ok()) std::abort();
    }
    for (auto _ : state) {
      auto all = store->GetAll();
      if (!all.ok() || all->size() != 100) std::abort();
    }
  }
  std::filesystem::remove(path);
  std::filesystem::remove(path.string() + "-wal");
  std::filesystem::remove(path.string() + "-shm");
}
BENCHMARK(BM_StoreLoadAll)->Unit(benchmark::kMillisecond)->UseRealTime();

}  // namespace
}  // namespace discern::recognition

BENCHMARK_MAIN();
