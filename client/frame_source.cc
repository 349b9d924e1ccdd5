#include "client/frame_source.h"

#include <utility>
#include <vector>

#include "absl/strings/match.h"
#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "core/io/sequence.h"
#include "core/synth/sequence_generator.h"

namespace discern::client {
namespace {

class SyntheticSource final : public FrameSource {
 public:
  explicit SyntheticSource(synth::SyntheticSequence sequence, uint64_t seed)
      : sequence_(std::move(sequence)), seed_(seed) {}
  int size() const override {
    return static_cast<int>(sequence_.frames.size());
  }
  std::string description() const override {
    return absl::StrCat("synthetic sequence (seed ", seed_, ", ", size(),
                        " frames)");
  }
  absl::StatusOr<RgbdFrame> Frame(int index) override {
    if (index < 0 || index >= size())
      return absl::OutOfRangeError(
          absl::StrCat("frame ", index, " of ", size()));
    return sequence_.frames[index].frame;
  }

 private:
  synth::SyntheticSequence sequence_;
  uint64_t seed_;
};

class RecordedSource final : public FrameSource {
 public:
  RecordedSource(std::unique_ptr<io::SequenceReader> reader, std::string path)
      : reader_(std::move(reader)), path_(std::move(path)) {}
  int size() const override { return static_cast<int>(reader_->size()); }
  std::string description() const override {
    return absl::StrCat(io::SequenceLayoutName(reader_->layout()), " sequence ",
                        path_, " (", size(), " frames)");
  }
  absl::StatusOr<RgbdFrame> Frame(int index) override {
    if (index < 0 || index >= size())
      return absl::OutOfRangeError(
          absl::StrCat("frame ", index, " of ", size()));
    return reader_->Read(static_cast<size_t>(index));
  }
  std::vector<std::string> notes() const override { return reader_->notes(); }
  std::vector<std::string> warnings() const override {
    return reader_->warnings();
  }

 private:
  std::unique_ptr<io::SequenceReader> reader_;
  std::string path_;
};

// The synthetic frames in [start_s, start_s + duration_s) of their timestamps.
absl::Status KeepWindow(const FrameSourceOptions& options,
                        std::vector<synth::SyntheticScene>* frames) {
  if (!(options.start_s >= 0.0) || !(options.duration_s >= 0.0))
    return absl::InvalidArgumentError("start_s, duration_s: must be >= 0");
  if (options.start_s == 0.0 && options.duration_s == 0.0)
    return absl::OkStatus();
  const int64_t t0 = frames->front().frame.timestamp_ns;
  const double from = options.start_s,
               to = options.duration_s > 0.0
                        ? options.start_s + options.duration_s
                        : 1e300;
  std::erase_if(*frames, [&](const synth::SyntheticScene& s) {
    const double t = (s.frame.timestamp_ns - t0) / 1e9;
    return t < from - 1e-9 || t >= to - 1e-9;
  });
  if (frames->empty())
    return absl::OutOfRangeError(
        absl::StrCat("source: no synthetic frames from ", options.start_s,
                     " s for ", options.duration_s, " s"));
  return absl::OkStatus();
}

}  // namespace

absl::StatusOr<std::unique_ptr<FrameSource>> OpenFrameSource(
    const std::string& spec, const FrameSourceOptions& options) {
  if (spec == "synthetic" || absl::StartsWith(spec, "synthetic:")) {
    int frames = options.synthetic_frames;
    if (spec != "synthetic" && (!absl::SimpleAtoi(spec.substr(10), &frames) ||
                                frames < 1 || frames > 10000)) {
      return absl::InvalidArgumentError(
          absl::StrCat("source: \"", spec,
                       "\": synthetic:N needs a frame count N in 1..10000"));
    }
    synth::SequenceOptions sequence_options;
    sequence_options.scene.seed = options.synthetic_seed;
    sequence_options.frame_count = frames;
    absl::StatusOr<synth::SyntheticSequence> sequence =
        synth::GenerateSequence(sequence_options);
    if (!sequence.ok()) return sequence.status();
    if (absl::Status s = KeepWindow(options, &sequence->frames); !s.ok())
      return s;
    return std::make_unique<SyntheticSource>(*std::move(sequence),
                                             options.synthetic_seed);
  }
  io::SequenceReaderOptions reader_options;
  if (options.intrinsics.width > 0)
    reader_options.intrinsics = options.intrinsics;
  reader_options.intrinsics_path = options.intrinsics_path;
  reader_options.start_s = options.start_s;
  reader_options.duration_s = options.duration_s;
  reader_options.max_time_difference_s = options.max_time_difference_s;
  reader_options.topics = options.topics;
  absl::StatusOr<std::unique_ptr<io::SequenceReader>> reader =
      io::SequenceReader::Create(spec, reader_options);
  if (!reader.ok()) return reader.status();
  if ((*reader)->size() == 0)
    return absl::InvalidArgumentError(
        absl::StrCat("source: \"", spec, "\" holds no frames"));
  return std::make_unique<RecordedSource>(*std::move(reader), spec);
}

}  // namespace discern::client
