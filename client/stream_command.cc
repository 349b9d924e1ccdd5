// The `stream` subcommand: a writer thread paces and sends the frames of a
// source over one StreamAnalyze call while the calling thread reads the results
// (in order), writes the output files and draws progress.

#include <atomic>
#include <deque>
#include <map>
#include <mutex>
#include <thread>

#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "client/commands.h"
#include "client/foxglove_writer.h"
#include "client/internal/command_util.h"
#include "client/progress.h"
#include "client/proto_convert.h"

namespace discern::client {
namespace {

using Clock = std::chrono::steady_clock;
using client_internal::MsBetween;

struct Sent {
  std::string frame_id;
  Clock::time_point at;
  cv::Mat rgb;  // kept only for overlays and --mcap
  // --mcap: the frame's recorded time (plus the loop's offset on later
  // passes) and its colour camera.
  int64_t timestamp_ns = 0;
  CameraIntrinsics intrinsics;
};

absl::Status ValidateStream(const StreamCommand& c, double* fps) {
  if (c.source.empty())
    return absl::InvalidArgumentError(
        "source: required (a folder, a glob or \"synthetic\")");
  *fps = 0.0;
  if (c.rate != "recorded" && c.rate != "max") {
    if (!absl::SimpleAtod(c.rate, fps) || !(*fps > 0.0) || *fps > 10000.0) {
      return absl::InvalidArgumentError(absl::StrCat(
          "rate: \"", c.rate,
          "\"; use recorded, max, or frames per second in (0, 10000]"));
    }
  }
  if (c.max_frames < 0)
    return absl::InvalidArgumentError("max_frames: must be >= 0");
  if (!(c.duration_s >= 0.0))
    return absl::InvalidArgumentError("duration_s: must be >= 0");
  if (!(c.start_s >= 0.0))
    return absl::InvalidArgumentError("start_s: must be >= 0");
  if (c.mode != "lossless" && c.mode != "realtime") {
    return absl::InvalidArgumentError(
        absl::StrCat("mode: \"", c.mode, "\"; use lossless or realtime"));
  }
  if (c.max_queued_frames < 0)
    return absl::InvalidArgumentError("max_queued_frames: must be >= 0");
  return absl::OkStatus();
}

}  // namespace

absl::Status RunStream(const CommandContext& context,
                       const StreamCommand& command) {
  double fps = 0.0;
  if (absl::Status s = ValidateStream(command, &fps); !s.ok()) return s;
  absl::StatusOr<v1::AnalyzeOptions> options =
      ToAnalyzeOptions(context.analysis);
  if (!options.ok()) return options.status();
  options->set_stream_mode(command.mode == "realtime"
                               ? v1::STREAM_MODE_REAL_TIME
                               : v1::STREAM_MODE_LOSSLESS);
  options->set_max_queued_frames(
      static_cast<uint32_t>(command.max_queued_frames));
  absl::StatusOr<std::unique_ptr<OutputWriter>> writer =
      client_internal::MaybeWriter(context);
  if (!writer.ok()) return writer.status();
  // Without --loop the duration is a window of the source's timestamps (a
  // seek, whatever the rate); with --loop it bounds the time spent sending.
  FrameSourceOptions source_options = command.source_options;
  source_options.start_s = command.start_s;
  if (!command.loop) source_options.duration_s = command.duration_s;
  absl::StatusOr<std::unique_ptr<FrameSource>> source =
      OpenFrameSource(command.source, source_options);
  if (!source.ok()) return source.status();
  absl::StatusOr<std::unique_ptr<DiscernClient>> client =
      client_internal::Connect(context);
  if (!client.ok()) return client.status();
  std::ostream& out = *context.out;
  for (const std::string& note : (*source)->notes())
    out << "source: " << note << "\n";
  for (const std::string& warning : (*source)->warnings())
    out << "warning: " << warning << "\n";
  out << "streaming " << (*source)->description() << " to "
      << context.connection.servers << " (" << command.mode << ", rate "
      << command.rate << (command.loop ? ", looping" : "") << ")\n";

  const int total = command.loop
                        ? command.max_frames
                        : (command.max_frames > 0
                               ? std::min(command.max_frames, (*source)->size())
                               : (*source)->size());
  absl::StatusOr<std::unique_ptr<FoxgloveWriter>> mcap_or =
      client_internal::MaybeMcap(context);
  if (!mcap_or.ok()) return mcap_or.status();
  std::unique_ptr<FoxgloveWriter> mcap = *std::move(mcap_or);
  const bool keep_rgb = (*writer != nullptr &&
                         (context.output.overlays || context.output.report)) ||
                        mcap != nullptr;
  const WireOptions wire{.encode_png = context.analysis.encode_png};

  std::unique_ptr<DiscernClient::Stream> stream = (*client)->StartStream();
  std::mutex mu;
  std::deque<Sent> in_flight;
  absl::Status send_status;
  std::atomic<bool> stop{false};
  std::atomic<int> sent{0};
  const Clock::time_point start = Clock::now();

  std::thread sender([&] {
    FrameSource& src = **source;
    int64_t first_ts = 0, last_ts = 0;
    int64_t pass_offset_ns = 0;
    bool have_first = false;
    for (int pass = 0;; ++pass) {
      for (int i = 0; i < src.size(); ++i) {
        if (stop.load() ||
            (command.max_frames > 0 && sent.load() >= command.max_frames) ||
            (command.loop && command.duration_s > 0.0 &&
             MsBetween(start, Clock::now()) >= command.duration_s * 1000.0)) {
          stream->WritesDone();
          return;
        }
        absl::StatusOr<RgbdFrame> frame = src.Frame(i);
        if (frame.ok() && pass > 0)
          frame->frame_id = absl::StrCat(frame->frame_id, "_pass", pass);
        absl::StatusOr<v1::Frame> wire_frame =
            frame.ok() ? FrameToProto(*frame, wire) : frame.status();
        if (!wire_frame.ok()) {
          std::lock_guard<std::mutex> lock(mu);
          send_status =
              absl::Status(wire_frame.status().code(),
                           absl::StrCat("source frame ", i, ": ",
                                        wire_frame.status().message()));
          stream->WritesDone();
          return;
        }
        if (!have_first) {
          first_ts = frame->timestamp_ns;
          have_first = true;
        }
        if (pass == 0) last_ts = std::max(last_ts, frame->timestamp_ns);
        Clock::time_point due = Clock::now();
        if (command.rate == "recorded") {
          due =
              start + std::chrono::nanoseconds(std::max<int64_t>(
                          0, frame->timestamp_ns - first_ts + pass_offset_ns));
        } else if (fps > 0.0) {
          due = start + std::chrono::nanoseconds(
                            static_cast<int64_t>(1e9 * sent.load() / fps));
        }
        std::this_thread::sleep_until(due);
        v1::StreamAnalyzeRequest request;
        *request.mutable_frame() = *std::move(wire_frame);
        if (sent.load() == 0) *request.mutable_options() = *options;
        {
          std::lock_guard<std::mutex> lock(mu);
          in_flight.push_back({frame->frame_id, Clock::now(),
                               keep_rgb ? ColorAsRgb(*frame) : cv::Mat(),
                               frame->timestamp_ns + pass_offset_ns,
                               frame->color_intrinsics});
        }
        if (!stream->Write(request))
          return;  // the server ended the call; Finish() tells why
        sent.fetch_add(1);
      }
      if (!command.loop) break;
      // The next pass starts one frame interval after this pass's last frame.
      const int64_t span = last_ts - first_ts;
      const int64_t interval =
          src.size() > 1 ? span / (src.size() - 1) : 33333333;
      pass_offset_ns += span + std::max<int64_t>(interval, 1);
    }
    stream->WritesDone();
  });

  Progress progress(
      out, {.total_frames = total > 0 ? total : -1, .tty = context.tty});
  std::vector<double> latencies, server_ms;
  std::map<std::string, std::vector<double>> stage_ms;
  int results = 0, errors = 0, dropped = 0;
  absl::Status write_status;
  v1::StreamAnalyzeResponse response;
  while (stream->Read(&response)) {
    const v1::AnalyzeResult& r = response.result();
    Sent entry{r.frame_id(), Clock::now(), cv::Mat(), r.timestamp_ns(), {}};
    {
      std::lock_guard<std::mutex> lock(mu);
      while (!in_flight.empty()) {
        Sent front = std::move(in_flight.front());
        in_flight.pop_front();
        if (front.frame_id == r.frame_id()) {
          entry = std::move(front);
          break;
        }
      }
    }
    const double latency_ms = MsBetween(entry.at, Clock::now());
    ++results;
    dropped += static_cast<int>(r.dropped_frames_before());
    if (r.has_error() && r.error().code() != 0) {
      ++errors;
      progress.Finish();
      out << "frame " << r.frame_id() << ": error "
          << absl::StatusCodeToString(
                 static_cast<absl::StatusCode>(r.error().code()))
          << ": " << r.error().message() << "\n";
      continue;
    }
    absl::StatusOr<FrameResult> result = FrameResultFromProto(
        r, {.pipeline = client_internal::FirstPipeline(*options)});
    if (!result.ok()) {
      write_status = result.status();
      stop.store(true);
      stream->Cancel();
      break;
    }
    result->latency_ms = latency_ms;
    latencies.push_back(latency_ms);
    for (const StageTiming& t : result->timings) {
      stage_ms[t.stage].push_back(t.ms);
      if (t.stage == "total") server_ms.push_back(t.ms);
    }
    if (mcap != nullptr) {
      if (absl::Status s = mcap->Write(entry.timestamp_ns, *result, r,
                                       entry.rgb, entry.intrinsics);
          !s.ok()) {
        write_status = s;
        stop.store(true);
        stream->Cancel();
        break;
      }
    }
    if (*writer != nullptr) {
      result->color_intrinsics = entry.intrinsics;
      if (absl::Status s = (*writer)->Write(*result, entry.rgb); !s.ok()) {
        write_status = s;
        stop.store(true);
        stream->Cancel();
        break;
      }
    }
    const double elapsed_s = MsBetween(start, Clock::now()) / 1000.0;
    progress.Update({.frames_done = results,
                     .fps = elapsed_s > 0 ? results / elapsed_s : 0.0,
                     .latency_ms = latency_ms,
                     .dropped = dropped,
                     .frame_id = result->frame_id,
                     .detail = client_internal::ResultSummary(*result)});
  }
  progress.Finish();
  stop.store(true);
  const absl::Status finish = stream->Finish();
  sender.join();
  const double elapsed_s = MsBetween(start, Clock::now()) / 1000.0;
  if (!write_status.ok()) return write_status;
  if (!send_status.ok()) return send_status;
  if (mcap != nullptr) {
    if (absl::Status s = mcap->Close(); !s.ok()) return s;
  }
  if (!finish.ok())
    return absl::Status(finish.code(),
                        absl::StrCat("StreamAnalyze: ", finish.message()));

  const LatencySummary latency = Summarize(latencies);
  out << absl::StrFormat(
      "stream: %d frames sent, %d results, %d dropped by the server, %d errors "
      "in %.2f s (%.1f fps)\n",
      sent.load(), results, dropped, errors, elapsed_s,
      elapsed_s > 0 ? results / elapsed_s : 0.0);
  Table latency_table = client_internal::LatencyTable("round trip", latency);
  latency_table.rows.push_back(
      client_internal::LatencyTable("server total", Summarize(server_ms))
          .rows[0]);
  Table stages{.header = {"stage", "frames", "median_ms", "p95_ms"},
               .rows = {}};
  for (const auto& [stage, values] : stage_ms) {
    stages.rows.push_back({stage, absl::StrCat(values.size()),
                           absl::StrFormat("%.1f", Percentile(values, 0.5)),
                           absl::StrFormat("%.1f", Percentile(values, 0.95))});
  }
  out << FormatTextTable(latency_table) << FormatTextTable(stages);
  if (mcap != nullptr) {
    out << "mcap: " << mcap->path() << " (" << mcap->frames_written()
        << " frames; open it in Foxglove or Lichtblick)\n";
  }
  if (*writer != nullptr) {
    out << "results: " << (*writer)->dir() << " ("
        << (*writer)->frames_written() << " frames: <frame_id>.json"
        << (context.output.labels ? ", <frame_id>_labels.png" : "") << ")\n";
    if (context.output.overlays || context.output.report)
      out << "overlays: " << (*writer)->overlay_dir() << "\n";
    if (context.output.report) {
      Report report{
          .title = absl::StrCat("discern stream: ", (*source)->description()),
          .summary = {{"server", context.connection.servers},
                      {"mode", command.mode},
                      {"rate", command.rate},
                      {"frames sent", absl::StrCat(sent.load())},
                      {"results", absl::StrCat(results)},
                      {"dropped by the server", absl::StrCat(dropped)},
                      {"errors", absl::StrCat(errors)},
                      {"throughput",
                       absl::StrFormat(
                           "%.2f frames/s",
                           elapsed_s > 0 ? results / elapsed_s : 0.0)}},
          .tables = {{"Latency", latency_table}, {"Server stages", stages}},
          .frames = {}};
      if (absl::Status s = (*writer)->WriteReport(std::move(report)); !s.ok())
        return s;
      out << "report: " << (*writer)->report_path() << "\n";
    }
  }
  if (errors > 0)
    return absl::AbortedError(
        absl::StrCat(errors, " of ", results, " frames failed on the server"));
  return absl::OkStatus();
}

}  // namespace discern::client
