// File: server/result_size.cc
//
// The size is tracked as an upper bound: removing a part lowers the serialized
// size by at least the part's own ByteSizeLong (its tag, its length prefix and
// the length prefixes of its parents shrink too), so once the bound fits, the
// message fits. The exact size is measured again at the end.

#include "server/result_size.h"

#include <algorithm>
#include <numeric>
#include <string>
#include <vector>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_join.h"

namespace discern::server {
namespace {

// Structure indices ordered worst first: the highest rank first, and among
// equal ranks (several pipelines) the later one first.
std::vector<int> WorstFirst(const v1::AnalyzeResult& result) {
  std::vector<int> order(result.structures_size());
  std::iota(order.begin(), order.end(), 0);
  std::stable_sort(order.begin(), order.end(), [&](int a, int b) {
    const uint32_t ra = result.structures(a).rank();
    const uint32_t rb = result.structures(b).rank();
    return ra != rb ? ra > rb : a > b;
  });
  return order;
}

// Keeps the structures whose `keep` entry is true, renumbering the detections'
// structure_index (-1 for a removed structure).
void KeepStructures(const std::vector<bool>& keep, v1::AnalyzeResult* result) {
  std::vector<int> new_index(keep.size(), -1);
  google::protobuf::RepeatedPtrField<v1::Structure> kept;
  for (size_t i = 0; i < keep.size(); ++i) {
    if (!keep[i]) continue;
    new_index[i] = kept.size();
    kept.Add()->Swap(result->mutable_structures(static_cast<int>(i)));
  }
  result->mutable_structures()->Swap(&kept);
  for (v1::Detection& d : *result->mutable_detections()) {
    const int s = d.structure_index();
    d.set_structure_index(
        s >= 0 && s < static_cast<int>(new_index.size()) ? new_index[s] : -1);
  }
}

}  // namespace

void TruncateUtf8(size_t max_bytes, std::string* text) {
  if (text->size() <= max_bytes) return;
  size_t end = max_bytes;
  // Step back over continuation bytes (10xxxxxx) to the start of a sequence.
  while (end > 0 && (static_cast<unsigned char>((*text)[end]) & 0xC0) == 0x80)
    --end;
  // A copy rather than resize(), so that the long string's memory is freed.
  *text = text->substr(0, end);
}

bool FitResultToSize(uint64_t max_send_bytes, v1::AnalyzeResult* result) {
  const uint64_t budget = max_send_bytes > kResultSizeReserveBytes
                              ? max_send_bytes - kResultSizeReserveBytes
                              : 0;
  const uint64_t original = result->ByteSizeLong();
  if (original <= budget) return false;
  uint64_t size = original;  // an upper bound of the serialized size
  std::vector<std::string> cuts;
  auto over = [&] { return size > budget; };

  // 1. Masks, worst structure first.
  const int structure_count = result->structures_size();
  int masks = 0;
  for (int i : WorstFirst(*result)) {
    if (!over()) break;
    v1::Structure* s = result->mutable_structures(i);
    if (!s->has_mask()) continue;
    size -= s->mask().ByteSizeLong();
    s->clear_mask();
    ++masks;
  }
  if (masks > 0) {
    cuts.push_back(absl::StrCat("the masks of ", masks, " of ", structure_count,
                                " structures (lowest ranks)"));
  }
  // 2. The label image.
  if (over() && !result->label_image_png().empty()) {
    size -= result->label_image_png().size();
    result->clear_label_image_png();
    cuts.push_back("the label image");
  }
  if (over() && !result->object_image_png().empty()) {
    size -= result->object_image_png().size();
    result->clear_object_image_png();
    cuts.push_back("the object image");
  }
  // 3. Features, worst structure first.
  int features = 0;
  for (int i : WorstFirst(*result)) {
    if (!over()) break;
    v1::Structure* s = result->mutable_structures(i);
    if (s->features().empty()) continue;
    for (const auto& [name, value] : s->features()) {
      (void)value;
      size -= name.size() + 8;  // the entry's key and double value
    }
    s->clear_features();
    ++features;
  }
  if (features > 0) {
    cuts.push_back(absl::StrCat("the features of ", features, " structures"));
  }
  // 4. Whole structures, worst first.
  if (over() && structure_count > 0) {
    std::vector<bool> keep(structure_count, true);
    int removed = 0;
    for (int i : WorstFirst(*result)) {
      if (!over()) break;
      size -= result->structures(i).ByteSizeLong();
      keep[i] = false;
      ++removed;
    }
    KeepStructures(keep, result);
    cuts.push_back(absl::StrCat(removed, " of ", structure_count,
                                " structures (lowest ranks)"));
  }
  // 5. Detections, last first.
  if (over() && result->detections_size() > 0) {
    const int total = result->detections_size();
    int removed = 0;
    while (over() && result->detections_size() > 0) {
      size -= result->detections(result->detections_size() - 1).ByteSizeLong();
      result->mutable_detections()->RemoveLast();
      ++removed;
    }
    for (v1::Structure& s : *result->mutable_structures()) {
      if (s.detection_index() >= result->detections_size()) {
        s.set_detection_index(-1);
        s.clear_label();
      }
    }
    cuts.push_back(absl::StrCat(removed, " of ", total, " detections"));
  }
  // 6. Planes, last first.
  if (over() && result->planes_size() > 0) {
    const int total = result->planes_size();
    int removed = 0;
    while (over() && result->planes_size() > 0) {
      size -= result->planes(result->planes_size() - 1).ByteSizeLong();
      result->mutable_planes()->RemoveLast();
      ++removed;
    }
    cuts.push_back(absl::StrCat(removed, " of ", total, " planes"));
  }
  // 7. Warnings, the dropped ids (the count stays), timings.
  if (over() && result->warnings_size() > 0) {
    for (const std::string& w : result->warnings()) size -= w.size();
    result->clear_warnings();
    cuts.push_back("the warnings");
  }
  if (over() && result->dropped_frame_ids_size() > 0) {
    for (const std::string& id : result->dropped_frame_ids()) size -= id.size();
    result->clear_dropped_frame_ids();
    cuts.push_back("dropped_frame_ids (dropped_frames_before is exact)");
  }
  if (over() && result->timings_size() > 0) {
    for (const v1::StageTiming& t : result->timings()) size -= t.ByteSizeLong();
    result->clear_timings();
    cuts.push_back("the timings");
  }
  if (over() && result->error().message().size() > 256) {
    size -= result->error().message().size() - 256;
    TruncateUtf8(256, result->mutable_error()->mutable_message());
    cuts.push_back("the error message after 256 bytes");
  }
  result->set_truncated(true);
  result->set_truncated_reason(absl::StrCat(
      "result of ", original, " bytes exceeds max_send_message_bytes ",
      max_send_bytes, "; cut: ",
      cuts.empty() ? std::string("nothing more could be cut")
                   : absl::StrJoin(cuts, ", ")));
  return true;
}

}  // namespace discern::server
