// The `load` subcommand: N concurrent StreamAnalyze calls over one channel (so
// a multi-address --server spreads them round-robin over the replicas), each
// sending frames as fast as the server takes them for a fixed time; prints
// throughput and latency percentiles.

#include <atomic>
#include <deque>
#include <mutex>
#include <thread>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "client/commands.h"
#include "client/internal/command_util.h"
#include "client/proto_convert.h"
#include "nlohmann/json.hpp"

namespace discern::client {
namespace {

using Clock = std::chrono::steady_clock;
using client_internal::MsBetween;

struct StreamStats {
  int sent = 0;
  int results = 0;
  int errors = 0;
  int dropped = 0;
  std::vector<double> latencies_ms;
  absl::Status status;
};

void RunOneStream(DiscernClient& client, int index,
                  const std::vector<v1::Frame>& frames,
                  const v1::AnalyzeOptions& options, Clock::time_point stop_at,
                  StreamStats* stats) {
  std::unique_ptr<DiscernClient::Stream> stream = client.StartStream();
  std::mutex mu;
  std::deque<std::pair<std::string, Clock::time_point>> in_flight;
  std::thread sender([&] {
    for (int n = 0; Clock::now() < stop_at; ++n) {
      v1::StreamAnalyzeRequest request;
      *request.mutable_frame() = frames[n % frames.size()];
      const std::string id = absl::StrCat("s", index, "_", n);
      request.mutable_frame()->set_frame_id(id);
      if (n == 0) *request.mutable_options() = options;
      {
        std::lock_guard<std::mutex> lock(mu);
        in_flight.emplace_back(id, Clock::now());
      }
      if (!stream->Write(request)) return;
      ++stats->sent;
    }
    stream->WritesDone();
  });
  v1::StreamAnalyzeResponse response;
  while (stream->Read(&response)) {
    const v1::AnalyzeResult& r = response.result();
    Clock::time_point sent_at = Clock::now();
    {
      std::lock_guard<std::mutex> lock(mu);
      while (!in_flight.empty()) {
        auto front = in_flight.front();
        in_flight.pop_front();
        if (front.first == r.frame_id()) {
          sent_at = front.second;
          break;
        }
      }
    }
    ++stats->results;
    stats->dropped += static_cast<int>(r.dropped_frames_before());
    if (r.has_error() && r.error().code() != 0) {
      ++stats->errors;
    } else {
      stats->latencies_ms.push_back(MsBetween(sent_at, Clock::now()));
    }
  }
  stats->status = stream->Finish();
  sender.join();
}

}  // namespace

absl::Status RunLoad(const CommandContext& context,
                     const LoadCommand& command) {
  if (command.streams < 1 || command.streams > 256)
    return absl::InvalidArgumentError("streams: must be in 1..256");
  if (!(command.duration_s > 0.0))
    return absl::InvalidArgumentError("duration_s: must be > 0");
  if (command.mode != "lossless" && command.mode != "realtime") {
    return absl::InvalidArgumentError(
        absl::StrCat("mode: \"", command.mode, "\"; use lossless or realtime"));
  }
  absl::StatusOr<v1::AnalyzeOptions> options =
      ToAnalyzeOptions(context.analysis);
  if (!options.ok()) return options.status();
  options->set_stream_mode(command.mode == "realtime"
                               ? v1::STREAM_MODE_REAL_TIME
                               : v1::STREAM_MODE_LOSSLESS);
  absl::StatusOr<std::unique_ptr<FrameSource>> source =
      OpenFrameSource(command.source);
  if (!source.ok()) return source.status();
  std::vector<v1::Frame> frames;
  for (int i = 0; i < (*source)->size(); ++i) {
    absl::StatusOr<RgbdFrame> frame = (*source)->Frame(i);
    if (!frame.ok()) return frame.status();
    absl::StatusOr<v1::Frame> wire =
        FrameToProto(*frame, {.encode_png = context.analysis.encode_png});
    if (!wire.ok()) return wire.status();
    frames.push_back(*std::move(wire));
  }
  absl::StatusOr<std::unique_ptr<DiscernClient>> client =
      client_internal::Connect(context);
  if (!client.ok()) return client.status();
  if (!(*client)->WaitForConnected(std::chrono::seconds(10))) {
    return absl::UnavailableError(absl::StrCat("load: no server reachable at ",
                                               context.connection.servers));
  }
  // round_robin picks among the replicas that are connected: wait until every
  // replica has answered once, so that the streams opened next spread over all
  // of them.
  if ((*client)->replica_count() > 1) {
    const int answered = (*client)->WaitForReplicas(std::chrono::seconds(20));
    if (answered < (*client)->replica_count() && !command.json) {
      *context.out << "load: only " << answered << " of "
                   << (*client)->replica_count()
                   << " replicas answered; streams go to those\n";
    }
  }

  std::vector<StreamStats> stats(command.streams);
  std::vector<std::thread> threads;
  const Clock::time_point start = Clock::now();
  const Clock::time_point stop_at =
      start +
      std::chrono::microseconds(static_cast<int64_t>(command.duration_s * 1e6));
  for (int i = 0; i < command.streams; ++i) {
    threads.emplace_back(RunOneStream, std::ref(**client), i, std::cref(frames),
                         std::cref(*options), stop_at, &stats[i]);
  }
  for (std::thread& t : threads) t.join();
  const double elapsed_s = MsBetween(start, Clock::now()) / 1000.0;

  std::vector<double> all;
  int sent = 0, results = 0, errors = 0, dropped = 0;
  absl::Status first_error;
  for (const StreamStats& s : stats) {
    all.insert(all.end(), s.latencies_ms.begin(), s.latencies_ms.end());
    sent += s.sent;
    results += s.results;
    errors += s.errors;
    dropped += s.dropped;
    if (!s.status.ok() && first_error.ok()) first_error = s.status;
  }
  const LatencySummary latency = Summarize(all);
  const double throughput =
      elapsed_s > 0 ? (results - errors) / elapsed_s : 0.0;
  std::ostream& out = *context.out;
  if (command.json) {
    nlohmann::json j{{"streams", command.streams},
                     {"duration_s", elapsed_s},
                     {"frames_sent", sent},
                     {"results", results},
                     {"errors", errors},
                     {"dropped", dropped},
                     {"throughput_fps", throughput},
                     {"latency_ms",
                      {{"mean", latency.mean_ms},
                       {"p50", latency.p50_ms},
                       {"p90", latency.p90_ms},
                       {"p95", latency.p95_ms},
                       {"p99", latency.p99_ms},
                       {"max", latency.max_ms}}}};
    nlohmann::json per_stream = nlohmann::json::array();
    for (const StreamStats& s : stats)
      per_stream.push_back(
          {{"sent", s.sent}, {"results", s.results}, {"errors", s.errors}});
    j["per_stream"] = per_stream;
    out << j.dump(1) << "\n";
  } else {
    out << absl::StrFormat(
               "load: %d streams for %.2f s over %d replica(s): %d frames "
               "sent, %d results (%.2f frames/s), "
               "%d errors, %d dropped\n",
               command.streams, elapsed_s, (*client)->replica_count(), sent,
               results, throughput, errors, dropped)
        << FormatTextTable(
               client_internal::LatencyTable("round trip", latency));
  }
  if (!first_error.ok())
    return absl::Status(first_error.code(),
                        absl::StrCat("StreamAnalyze: ", first_error.message()));
  if (errors > 0)
    return absl::AbortedError(
        absl::StrCat(errors, " of ", results, " frames failed on the server"));
  return absl::OkStatus();
}

}  // namespace discern::client
