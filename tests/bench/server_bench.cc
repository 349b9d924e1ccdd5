// Benchmarks of discern-server over loopback (an in-process DiscernServer on
// 127.0.0.1, real HTTP/2):
//  - BM_Streams/N: N concurrent LOSSLESS StreamAnalyze calls of 640x480
//  synthetic frames (tabletop pipeline);
//    counters: frames/s over all streams and p50 / p99 client-side latency
//    (send -> result) per frame.
//  - BM_TransportShare: unary Analyze of 640x480 frames (structure discovery,
//  the default pipeline); the
//    transport's share = (client round trip - server "pipeline" time) / server
//    "pipeline" time, medians; /-1 with the server's default stream window,
//    /0 with gRPC's automatic one.
// Run: build-<you>/tests/bench/server_bench (add --benchmark_filter=... to pick
// one).

#include <algorithm>
#include <map>
#include <mutex>
#include <thread>

#include "absl/strings/str_cat.h"
#include "absl/time/clock.h"
#include "benchmark/benchmark.h"
#include "grpcpp/create_channel.h"
#include "server/proto_conversions.h"
#include "server/server.h"
#include "tests/bench/synthetic_proto_frames.h"

namespace discern::server {
namespace {

const std::vector<v1::Frame>& Frames() { return bench::SyntheticProtoFrames(); }

// The server with the default stream window (window_bytes < 0) or the given
// one (0 = gRPC's automatic window), started on first use.
DiscernServer& Server(int64_t window_bytes = -1) {
  static std::mutex mu;
  static auto* servers = new std::map<int64_t, DiscernServer*>();
  std::lock_guard<std::mutex> lock(mu);
  DiscernServer*& server = (*servers)[window_bytes];
  if (server == nullptr) {
    ServerConfig c;
    c.port = 0;
    c.model_store = ":memory:";
    c.log_level = "error";
    c.worker_threads =
        static_cast<int>(std::max(2u, std::thread::hardware_concurrency()));
    if (window_bytes >= 0) c.stream_window_bytes = window_bytes;
    absl::StatusOr<std::unique_ptr<DiscernServer>> s = DiscernServer::Start(c);
    server = s.ok() ? s->release() : nullptr;
  }
  return *server;
}

std::unique_ptr<v1::Discern::Stub> Stub(int64_t window_bytes = -1) {
  grpc::ChannelArguments args;
  args.SetMaxReceiveMessageSize(64 << 20);
  // A channel per stream, as separate robots would have.
  args.SetInt("discern.bench.unique",
              static_cast<int>(reinterpret_cast<intptr_t>(&args) & 0x7fffffff));
  return v1::Discern::NewStub(
      grpc::CreateCustomChannel(Server(window_bytes).address(),
                                grpc::InsecureChannelCredentials(), args));
}

double Percentile(std::vector<double> v, double p) {
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  return v[std::min(v.size() - 1,
                    static_cast<size_t>(p * (v.size() - 1) + 0.5))];
}

void BM_Streams(benchmark::State& state) {
  const int streams = static_cast<int>(state.range(0));
  constexpr int kFramesPerStream = 8;
  if (Frames().empty() || &Server() == nullptr) {
    state.SkipWithError("no frames or server");
    return;
  }
  std::vector<double> latencies_ms;
  std::mutex mu;
  int64_t frames_done = 0;
  double seconds = 0.0;
  for (auto _ : state) {
    const absl::Time start = absl::Now();
    std::vector<std::thread> threads;
    for (int s = 0; s < streams; ++s) {
      threads.emplace_back([&, s] {
        auto stub = Stub();
        grpc::ClientContext context;
        auto stream = stub->StreamAnalyze(&context);
        std::map<std::string, absl::Time> sent;
        std::mutex sent_mu;
        std::thread reader([&] {
          v1::StreamAnalyzeResponse r;
          while (stream->Read(&r)) {
            const absl::Time now = absl::Now();
            std::lock_guard<std::mutex> lock(sent_mu);
            const double ms =
                absl::ToDoubleMilliseconds(now - sent[r.result().frame_id()]);
            std::lock_guard<std::mutex> lock2(mu);
            latencies_ms.push_back(ms);
            ++frames_done;
          }
        });
        for (int i = 0; i < kFramesPerStream; ++i) {
          v1::StreamAnalyzeRequest request;
          *request.mutable_frame() = Frames()[(i + s) % Frames().size()];
          const std::string id = absl::StrCat("s", s, "-", i);
          request.mutable_frame()->set_frame_id(id);
          if (i == 0)
            request.mutable_options()->add_pipelines(v1::PIPELINE_TABLETOP);
          {
            std::lock_guard<std::mutex> lock(sent_mu);
            sent[id] = absl::Now();
          }
          if (!stream->Write(request)) break;
        }
        stream->WritesDone();
        reader.join();
        stream->Finish();
      });
    }
    for (std::thread& t : threads) t.join();
    seconds += absl::ToDoubleSeconds(absl::Now() - start);
  }
  state.counters["frames_per_s"] = frames_done / std::max(seconds, 1e-9);
  state.counters["p50_ms"] = Percentile(latencies_ms, 0.5);
  state.counters["p99_ms"] = Percentile(latencies_ms, 0.99);
  state.counters["frames"] = static_cast<double>(frames_done);
}
BENCHMARK(BM_Streams)
    ->Arg(1)
    ->Arg(4)
    ->Arg(16)
    ->Iterations(1)
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();

void BM_TransportShare(benchmark::State& state) {
  const int64_t window = state.range(0);
  if (Frames().empty() || &Server(window) == nullptr) {
    state.SkipWithError("no frames or server");
    return;
  }
  auto stub = Stub(window);
  std::vector<double> transport_ms, core_ms, share;
  size_t i = 0;
  for (auto _ : state) {
    v1::AnalyzeRequest request;
    *request.mutable_frame() = Frames()[i++ % Frames().size()];
    v1::AnalyzeResponse response;
    grpc::ClientContext context;
    const absl::Time start = absl::Now();
    const grpc::Status status = stub->Analyze(&context, request, &response);
    const double rtt = absl::ToDoubleMilliseconds(absl::Now() - start);
    if (!status.ok()) {
      state.SkipWithError(status.error_message().c_str());
      return;
    }
    double core = 0.0;
    for (const v1::StageTiming& t : response.result().timings()) {
      if (t.stage() == "pipeline") core = t.ms();
    }
    transport_ms.push_back(rtt - core);
    core_ms.push_back(core);
    share.push_back(100.0 * (rtt - core) / std::max(core, 1e-9));
  }
  state.counters["core_ms_p50"] = Percentile(core_ms, 0.5);
  state.counters["transport_ms_p50"] = Percentile(transport_ms, 0.5);
  state.counters["transport_share_pct_p50"] = Percentile(share, 0.5);
}
// Arg: the server's stream_window_bytes (-1 = its default, 0 = gRPC's
// automatic window): what the fixed window costs a 2.1 MB request.
BENCHMARK(BM_TransportShare)
    ->Arg(-1)
    ->Arg(0)
    ->Iterations(10)
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();

}  // namespace
}  // namespace discern::server

BENCHMARK_MAIN();
