#include "core/segmentation/image_graph.h"

#include <algorithm>
#include <cmath>
#include <memory>
#include <vector>

#include "absl/strings/str_cat.h"
#include "core/segmentation/parallel.h"
#include "core/segmentation/scratch_pool.h"
#include "opencv2/imgproc.hpp"

namespace discern::segmentation {

absl::Status Validate(const ImageGraphOptions& options) {
  if (!(options.smoothing_sigma_px >= 0.0 &&
        options.smoothing_sigma_px <= 10.0)) {
    return absl::InvalidArgumentError(
        absl::StrCat("smoothing_sigma_px: must be in [0, 10], got ",
                     options.smoothing_sigma_px));
  }
  if (!(options.weight_quantum > 0.0f && options.weight_quantum <= 16.0f)) {
    return absl::InvalidArgumentError(absl::StrCat(
        "weight_quantum: must be in (0, 16], got ", options.weight_quantum));
  }
  if (options.num_threads < 0) {
    return absl::InvalidArgumentError(
        absl::StrCat("num_threads: must be >= 0, got ", options.num_threads));
  }
  return absl::OkStatus();
}

namespace {

constexpr uint32_t kMaxWeightQ = 1u << 24;  // as QuantiseWeight

// The per-call temporaries (the float image and one weight per edge slot),
// kept for the next call: fresh memory costs a page fault per 4 KiB, which on
// a 640x480 image was most of the graph's cost. Up to kMaxPooled sets are
// kept, one per concurrent caller.
struct Scratch {
  cv::Mat smoothed;
  std::vector<uint32_t> weight_q;  // 4 slots per pixel, kNoGridEdge where none
  std::vector<std::vector<uint32_t>> count;  // per band of rows
};

ScratchPool<Scratch>& Pool() { return ScratchPool<Scratch>::Global(); }

// std::lround(v) for 0 <= v < 2^31, inline: v + 0.5 is exact in double.
inline uint32_t RoundQ(float v) {
  const double r = static_cast<double>(v) + 0.5;
  return r < kMaxWeightQ ? static_cast<uint32_t>(r) : kMaxWeightQ;
}

// The weights of the edges from rows [y0, y1) (4 slots per pixel from `out`,
// the slots of row y0) and their histogram `count`.
template <int kChannels>
void ComputeWeights(const cv::Mat& f, float inv_q, int y0, int y1,
                    uint32_t* out, std::vector<uint32_t>& count) {
  const int w = f.cols, h = f.rows;
  auto dist = [](const float* p, const float* q) {
    float s = 0.0f;
    for (int c = 0; c < kChannels; ++c) {
      const float d = p[c] - q[c];
      s += d * d;
    }
    return std::sqrt(s);
  };
  auto put = [&](uint32_t* slot, float weight) {
    const uint32_t wq = RoundQ(weight * inv_q);
    *slot = wq;
    if (wq >= count.size()) count.resize(static_cast<size_t>(wq) + 1, 0);
    ++count[wq];
  };
  for (int y = y0; y < y1; ++y) {
    const float* row = f.ptr<float>(y);
    const float* next = y + 1 < h ? f.ptr<float>(y + 1) : nullptr;
    for (int x = 0; x < w; ++x, out += 4) {
      const float* p = row + x * kChannels;
      out[0] = out[1] = out[2] = out[3] = kNoGridEdge;
      if (x + 1 < w) put(out, dist(p, p + kChannels));
      if (next != nullptr) {
        const float* below = next + x * kChannels;
        put(out + 1, dist(p, below));
        if (x + 1 < w) put(out + 2, dist(p, below + kChannels));
        if (x > 0) put(out + 3, dist(p, below - kChannels));
      }
    }
  }
}

}  // namespace

absl::StatusOr<SortedGraph> BuildImageGraph(const cv::Mat& image,
                                            const ImageGraphOptions& options) {
  if (absl::Status s = Validate(options); !s.ok()) return s;
  if (image.empty()) return absl::InvalidArgumentError("image: is empty");
  if (image.type() != CV_8UC3 && image.type() != CV_8UC1) {
    return absl::InvalidArgumentError("image: must be CV_8UC3 or CV_8UC1");
  }
  const int w = image.cols, h = image.rows, ch = image.channels();
  // Grid entries hold a vertex number (4x4 tiles, partial tiles padded) in
  // 30 bits.
  if ((static_cast<int64_t>(w) + 15) * (h + 15) >= (int64_t{1} << 30)) {
    return absl::InvalidArgumentError(
        absl::StrCat("image: ", w, "x", h, " is too large (2^30 pixels)"));
  }
  std::unique_ptr<Scratch> scratch = Pool().Take();
  cv::Mat& f = scratch->smoothed;
  image.convertTo(f, CV_MAKETYPE(CV_32F, ch));
  if (options.smoothing_sigma_px > 0.0) {
    // FH's reference code uses a kernel of half-width ceil(4 sigma).
    const int half =
        static_cast<int>(std::ceil(4.0 * options.smoothing_sigma_px));
    cv::GaussianBlur(f, f, cv::Size(2 * half + 1, 2 * half + 1),
                     options.smoothing_sigma_px, options.smoothing_sigma_px,
                     cv::BORDER_REPLICATE);
  }
  // Weights first (one slot per pixel and direction, with a histogram), then
  // a stable counting sort that writes each edge's entry straight to its
  // place: pixels in order, directions right, down, down-right, down-left,
  // the construction order of FH's reference code.
  // The rows are cut into one band per thread; each band has its own
  // histogram and writes its edges after those of the bands above it among
  // the edges of equal weight, so the graph is the same for any thread count.
  const float inv_q = 1.0f / options.weight_quantum;
  std::vector<uint32_t>& weight_q = scratch->weight_q;
  weight_q.resize(static_cast<size_t>(w) * h * 4);
  const int bands = WorkerCount(h, options.num_threads);
  std::vector<std::vector<uint32_t>>& counts = scratch->count;
  counts.resize(bands);
  const size_t max_q =
      static_cast<size_t>(std::sqrt(static_cast<float>(ch)) * 256.0f * inv_q) +
      2;
  ParallelFor(bands, bands, [&](int b) {
    const int y0 = GridBandRow(h, b, bands), y1 = GridBandRow(h, b + 1, bands);
    counts[b].assign(max_q, 0);
    uint32_t* out = weight_q.data() + static_cast<size_t>(y0) * w * 4;
    if (ch == 3) {
      ComputeWeights<3>(f, inv_q, y0, y1, out, counts[b]);
    } else {
      ComputeWeights<1>(f, inv_q, y0, y1, out, counts[b]);
    }
  });
  SortedGraph graph;
  graph.num_vertices = w * h;
  graph.weight_quantum = options.weight_quantum;
  graph.grid = SortGridSlots(w, h, weight_q.data(), counts, bands);
  Pool().Give(std::move(scratch));
  return graph;
}

}  // namespace discern::segmentation
