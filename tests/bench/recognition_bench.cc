// Recognition speed: one 640x480 frame (a registered object pasted into
// clutter) against 10 and 100 registered models, with six candidate regions
// (as the service passes the structures) or the whole frame, in three doubling
// modes (mode 0 the defaults: small regions doubled; 1 every area doubled,
// Lowe's; 2 none; 3 the defaults with the areas in turn, not in parallel), with
// and without the pose step; the pose step on a frame with depth; SIFT
// extraction alone; adding one model to an index of N; the store's Add (one
// fsync'ed transaction) and loading every model.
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
#include "tests/core/recognition/plane_renders.h"
#include "tests/core/recognition/synthetic_scenes.h"
#include "tests/testing/process_cpu.h"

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

using ::discern::testing::ProcessCpuSeconds;

testing::SyntheticScene Scene() {
  const cv::Mat background = testing::Texture({640, 480}, 424242, 120);
  return testing::PasteObject(testing::Texture({240, 180}, 1000 + 3, 40),
                              background, 99);
}

RgbdFrame SceneFrame() {
  RgbdFrame frame;
  frame.color = Scene().frame_rgb;
  frame.color_format = ColorFormat::kRgb8;
  frame.color_intrinsics = KinectIntrinsics();
  return frame;
}

// Candidate regions as a segmentation of a tabletop gives them: the object's
// box and five other structures of mOSD-like sizes (mOSD objects' larger box
// side: median ~150 px), at fixed places that avoid the object.
std::vector<Structure> SceneRegions() {
  const testing::SyntheticScene scene = Scene();
  const cv::Rect object =
      cv::boundingRect(scene.true_corners) & cv::Rect(0, 0, 640, 480);
  std::vector<Structure> regions;
  auto add = [&](const cv::Rect& r) {
    Structure s;
    s.box = {r.x, r.y, r.x + r.width - 1, r.y + r.height - 1};
    regions.push_back(std::move(s));
  };
  add(object);
  const std::vector<cv::Size> sizes = {
      {150, 120}, {120, 150}, {160, 140}, {100, 90}, {180, 110}};
  size_t next = 0;
  for (int y = 10; y + 150 <= 480 && next < sizes.size(); y += 160) {
    for (int x = 10; x + 180 <= 640 && next < sizes.size(); x += 200) {
      const cv::Rect r(cv::Point(x, y), sizes[next]);
      if ((r & object).area() > 0) continue;
      add(r);
      ++next;
    }
  }
  return regions;
}

// The frame-doubling modes the benchmarks compare.
enum Mode { kDefault = 0, kAllDoubled = 1, kNeverDoubled = 2, kSequential = 3 };

RecognizeOptions OptionsFor(int64_t mode) {
  RecognizeOptions o;
  if (mode == kAllDoubled) {
    o.double_max_region_px = 100000;
    o.max_doubled_area_fraction = 16;
  }
  if (mode == kNeverDoubled) o.sift.double_image = false;
  if (mode == kSequential) o.parallel_areas = false;
  return o;
}

// range(0) models; range(1) the mode; range(2) = 1 with the candidate regions,
// 0 for the whole frame; range(3) estimate_pose (the frame has no depth and
// the models no 3D points, so 0 is the reference: the cost of looking).
void BM_Recognize(benchmark::State& state) {
  RecognizeOptions options = OptionsFor(state.range(1));
  options.estimate_pose = state.range(3) != 0;
  auto recognizer = *Recognizer::Create();
  int keypoints = 0;
  for (int i = 0; i < state.range(0); ++i) {
    if (!recognizer->AddModel(Models()[i]).ok()) std::abort();
    keypoints += Models()[i].KeypointCount();
  }
  const RgbdFrame frame = SceneFrame();
  const std::vector<Structure> regions = SceneRegions();
  const std::vector<Structure>* given =
      state.range(2) != 0 ? &regions : nullptr;
  size_t found = 0;
  const double cpu0 = ProcessCpuSeconds();
  for (auto _ : state) {
    absl::StatusOr<std::vector<Detection>> d =
        recognizer->Recognize(frame, options, given);
    if (!d.ok()) std::abort();
    found = d->size();
    benchmark::DoNotOptimize(d);
  }
  state.counters["process_cpu_ms"] = 1e3 * (ProcessCpuSeconds() - cpu0) /
                                     static_cast<double>(state.iterations());
  state.counters["models"] = static_cast<double>(state.range(0));
  state.counters["db_keypoints"] = keypoints;
  state.counters["segments"] = recognizer->SegmentCount();
  state.counters["detections"] = static_cast<double>(found);
}
BENCHMARK(BM_Recognize)
    ->ArgsProduct(
        {{10, 100}, {kDefault, kAllDoubled, kNeverDoubled}, {1, 0}, {1}})
    ->Args({10, kSequential, 1, 1})
    ->Args({100, kSequential, 1, 1})
    ->Args({10, kDefault, 1, 0})
    ->Args({10, kDefault, 0, 0})
    ->ArgNames({"models", "mode", "regions", "pose"})
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();

// The pose step's cost: 10 models, the object's box as the candidate region,
// a registered Kinect frame of object 3 as a 0.24 x 0.18 m plane tilted 30
// degrees at 0.8 m (tests/core/recognition/plane_renders.h, Kinect-like depth
// noise). range(0) = estimate_pose; range(1) = 0: object 3 registered
// without depth (the plane made metric from the frame's depth), 1: registered
// with depth from a fronto-parallel render at 0.7 m (PnP on its 3D points).
void BM_RecognizePose(benchmark::State& state) {
  const CameraIntrinsics k = KinectIntrinsics();
  const cv::Mat texture = testing::Texture({240, 180}, 1000 + 3, 40);
  const cv::Mat background = testing::Texture({640, 480}, 424242, 120);
  auto recognizer = *Recognizer::Create();
  for (int i = 0; i < 10; ++i) {
    if (i == 3 && state.range(1) == 1) {
      const testing::PlaneRender trained = testing::RenderPlane(
          texture, background, testing::MakePose(0, 0, 0, {0, 0, 0.7}), k, 1);
      absl::StatusOr<ObjectModel> m =
          BuildModel("object3", {TrainingImage{.image = trained.rgb,
                                               .mask = trained.mask,
                                               .depth_m = trained.depth_m,
                                               .intrinsics = k}});
      if (!m.ok()) std::abort();
      m->id = 4;
      if (!recognizer->AddModel(*m).ok()) std::abort();
      continue;
    }
    if (!recognizer->AddModel(Models()[i]).ok()) std::abort();
  }
  const testing::PlaneRender render = testing::RenderPlane(
      texture, background, testing::MakePose(30, 40, 20, {0.02, 0.01, 0.8}), k,
      2);
  const RgbdFrame frame = MakeRegisteredFrame(render.rgb, render.depth_m, k);
  const cv::Rect r = cv::boundingRect(render.mask);
  Structure region;
  region.box = {r.x, r.y, r.x + r.width - 1, r.y + r.height - 1};
  const std::vector<Structure> regions = {region};
  RecognizeOptions options;
  options.estimate_pose = state.range(0) != 0;
  int posed = 0;
  size_t found = 0;
  const double cpu0 = ProcessCpuSeconds();
  for (auto _ : state) {
    absl::StatusOr<std::vector<Detection>> d =
        recognizer->Recognize(frame, options, &regions);
    if (!d.ok()) std::abort();
    posed = 0;
    found = d->size();
    for (const Detection& det : *d) posed += det.pose.has_value();
    benchmark::DoNotOptimize(d);
  }
  state.counters["process_cpu_ms"] = 1e3 * (ProcessCpuSeconds() - cpu0) /
                                     static_cast<double>(state.iterations());
  state.counters["posed"] = posed;
  state.counters["detections"] = static_cast<double>(found);
}
BENCHMARK(BM_RecognizePose)
    ->ArgsProduct({{0, 1}, {0, 1}})
    ->ArgNames({"pose", "model_depth"})
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();

void BM_SiftOnly(benchmark::State& state) {
  const RgbdFrame frame = SceneFrame();
  const cv::Mat gray = ColorAsGray(frame);
  SiftOptions options;
  options.double_image = state.range(0) != 0;
  size_t n = 0;
  const double cpu0 = ProcessCpuSeconds();
  for (auto _ : state) {
    absl::StatusOr<SiftFeatures> f = ExtractSift(gray, cv::Mat(), options);
    if (!f.ok()) std::abort();
    n = f->keypoints.size();
  }
  state.counters["process_cpu_ms"] = 1e3 * (ProcessCpuSeconds() - cpu0) /
                                     static_cast<double>(state.iterations());
  state.counters["keypoints"] = static_cast<double>(n);
}
BENCHMARK(BM_SiftOnly)
    ->Arg(1)
    ->Arg(0)
    ->ArgName("double_image")
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();

// One SIFT call (Lowe's doubling allowed) on the scene resized to a width of
// N pixels (4:3): up to sift.max_pixels (2 MP in the first octave) the cost
// grows with the pixels, beyond it the image is searched scaled down, so one
// call, which nothing can interrupt, stays bounded whatever the image size.
void BM_SiftLargeImage(benchmark::State& state) {
  const cv::Mat gray = ColorAsGray(SceneFrame());
  const int width = static_cast<int>(state.range(0));
  cv::Mat image;
  cv::resize(gray, image, cv::Size(width, width * 3 / 4), 0, 0,
             cv::INTER_CUBIC);
  const SiftOptions options;
  size_t n = 0;
  const double cpu0 = ProcessCpuSeconds();
  for (auto _ : state) {
    absl::StatusOr<SiftFeatures> f = ExtractSift(image, cv::Mat(), options);
    if (!f.ok()) std::abort();
    n = f->keypoints.size();
  }
  state.counters["process_cpu_ms"] = 1e3 * (ProcessCpuSeconds() - cpu0) /
                                     static_cast<double>(state.iterations());
  state.counters["keypoints"] = static_cast<double>(n);
  const double s = SiftBaseScale(image.size(), options);
  state.counters["first_octave_mpx"] = s * s * image.total() / 1e6;
}
BENCHMARK(BM_SiftLargeImage)
    ->Arg(640)
    ->Arg(1280)
    ->Arg(2560)
    ->Arg(4096)
    ->ArgName("width")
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
