// Soak and overload benchmarks of discern-server run as a child process
// (docs/hardening.md). The server is the real binary on a free loopback port
// with its Prometheus endpoint on; the clients are gRPC streams in this
// process, one channel (connection) per stream, as separate robots would have.
//
//  - BM_Soak: --soak_streams LOSSLESS streams send 640x480 synthetic frames at
//    full speed (structure discovery + tabletop + recognition against one
//    registered model) for --soak_seconds (default 600). Every call streams
//    --soak_frames_per_call frames and is then replaced by a new call on a new
//    channel, so that streams and connections are opened and closed all along.
//    The server's resident memory (VmRSS of /proc/<pid>/status) is sampled
//    every --sample_seconds and printed; counters give the RSS at the end of
//    --warmup_seconds, at the end, the growth in between and the least-squares
//    slope of the samples after the warm-up.
//  - BM_Overload: 4 x hardware_concurrency REAL_TIME streams, each sending
//    --overload_fps frames per second (a camera) for --overload_seconds, to a
//    server with one worker per core. Prints per stream the frames sent,
//    results, drops reported, and the median and p99 latency (send -> result)
//    of the analysed frames; checks that the server's dropped-frame counter
//    equals the drops the streams were told about, that every frame is either
//    analysed or reported dropped, and that the server is still healthy and
//    exits 0 on SIGTERM afterwards.
//
// Run: build-<you>/tests/bench/soak_bench [--benchmark_filter=Soak|Overload]
//      [--soak_seconds=600] [--warmup_seconds=120] [--sample_seconds=5]
//      [--soak_streams=2] [--soak_frames_per_call=200] [--overload_seconds=60]
//      [--overload_fps=30] [--pipelines=structure,tabletop] [--server=PATH]
//      (--pipelines: a comma list of structure, tabletop, hough; the default
//      is structure,tabletop, recognition runs on the first's structures)

#include <fcntl.h>
#include <poll.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <map>
#include <memory>
#include <mutex>
#include <numeric>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "absl/strings/match.h"
#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_split.h"
#include "benchmark/benchmark.h"
// Eigen (through the frames) before httplib.h: httplib pulls <resolv.h>, whose
// _res macro breaks Eigen's parameter names.
#include "core/synth/sequence_generator.h"
#include "discern/v1/discern_service.grpc.pb.h"
#include "grpcpp/create_channel.h"
#include "httplib.h"
#include "server/proto_conversions.h"
#include "tests/bench/synthetic_proto_frames.h"

namespace discern::server {
namespace {

using Clock = std::chrono::steady_clock;

struct Flags {
  double soak_seconds = 600;
  double warmup_seconds = 120;
  double sample_seconds = 5;
  int soak_streams = 2;
  int soak_frames_per_call = 200;
  double overload_seconds = 60;
  double overload_fps = 30;
  std::string server = DISCERN_SERVER_BINARY;
  std::vector<v1::Pipeline> pipelines = {v1::PIPELINE_STRUCTURE_DISCOVERY,
                                         v1::PIPELINE_TABLETOP};
};
Flags& GetFlags() {
  static Flags flags;
  return flags;
}

double Seconds(Clock::duration d) {
  return std::chrono::duration<double>(d).count();
}

// A duration of `seconds` in the clock's units.
Clock::duration SecondsDuration(double seconds) {
  return std::chrono::duration_cast<Clock::duration>(
      std::chrono::duration<double>(seconds));
}

double Percentile(std::vector<double> v, double p) {
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  return v[std::min(v.size() - 1,
                    static_cast<size_t>(p * (v.size() - 1) + 0.5))];
}

// The discern-server child: started with --port 0 --metrics_port 0, the
// addresses read from its stdout.
class ServerChild {
 public:
  static std::unique_ptr<ServerChild> Start(int worker_threads,
                                            std::string* error) {
    int out[2];
    if (::pipe(out) != 0) {
      *error = "pipe failed";
      return nullptr;
    }
    const std::string workers = absl::StrCat(worker_threads);
    std::vector<std::string> argv = {
        GetFlags().server,   "--port=0",
        "--metrics_port=0",  "--model_store=:memory:",
        "--log_level=error", "--worker_threads=" + workers};
    const pid_t pid = ::fork();
    if (pid == 0) {
      ::dup2(out[1], STDOUT_FILENO);
      ::close(out[0]);
      ::close(out[1]);
      std::vector<char*> args;
      for (std::string& a : argv) args.push_back(a.data());
      args.push_back(nullptr);
      ::execv(args[0], args.data());
      ::_exit(127);
    }
    ::close(out[1]);
    auto child = std::unique_ptr<ServerChild>(new ServerChild());
    child->pid_ = pid;
    child->stdout_fd_ = out[0];
    std::string text;
    const Clock::time_point deadline = Clock::now() + std::chrono::seconds(60);
    const auto started = [&text] {
      const size_t at = text.find("metrics on ");
      return at != std::string::npos &&
             text.find('\n', at) != std::string::npos;
    };
    while (!started() && Clock::now() < deadline) {
      pollfd fd = {out[0], POLLIN, 0};
      if (::poll(&fd, 1, 500) <= 0) continue;
      char buf[512];
      const ssize_t n = ::read(out[0], buf, sizeof(buf));
      if (n <= 0) break;
      text.append(buf, static_cast<size_t>(n));
    }
    const auto field = [&](const std::string& key) -> std::string {
      const size_t at = text.find(key);
      if (at == std::string::npos) return "";
      const size_t end = text.find('\n', at);
      if (end == std::string::npos) return "";
      return text.substr(at + key.size(), end - at - key.size());
    };
    child->address_ = field("listening on ");
    const std::string metrics = field("metrics on ");
    const size_t colon = metrics.rfind(':');
    if (child->address_.empty() || colon == std::string::npos ||
        !absl::SimpleAtoi(metrics.substr(colon + 1), &child->metrics_port_)) {
      *error = "server did not start: stdout \"" + text + "\"";
      return nullptr;
    }
    return child;
  }

  ~ServerChild() {
    if (pid_ > 0 && !exited_) {
      ::kill(pid_, SIGKILL);
      ::waitpid(pid_, nullptr, 0);
    }
    if (stdout_fd_ >= 0) ::close(stdout_fd_);
  }

  const std::string& address() const { return address_; }

  // The server's resident memory in MB (VmRSS), or -1 when unreadable.
  double RssMb() const {
    std::ifstream in(absl::StrCat("/proc/", pid_, "/status"));
    std::string line;
    while (std::getline(in, line)) {
      if (absl::StartsWith(line, "VmRSS:")) {
        std::istringstream fields(line.substr(6));
        double kb = 0;
        fields >> kb;
        return kb / 1024.0;
      }
    }
    return -1;
  }

  // True while the process runs; records its exit status once it ended.
  bool Alive() {
    if (exited_) return false;
    int status = 0;
    if (::waitpid(pid_, &status, WNOHANG) == pid_) {
      exited_ = true;
      status_ = status;
    }
    return !exited_;
  }

  // The sum of the samples of `metric` on /metrics; -1 when it does not
  // answer.
  double Metric(const std::string& metric) const {
    httplib::Client http("127.0.0.1", metrics_port_);
    http.set_read_timeout(10, 0);
    httplib::Result r = http.Get("/metrics");
    if (!r || r->status != 200) return -1;
    double sum = 0;
    std::istringstream lines(r->body);
    std::string line;
    while (std::getline(lines, line)) {
      if (!absl::StartsWith(line, metric)) continue;
      const char next = line.size() > metric.size() ? line[metric.size()] : 0;
      if (next != ' ' && next != '{') continue;
      double v = 0;
      if (absl::SimpleAtod(line.substr(line.rfind(' ') + 1), &v)) sum += v;
    }
    return sum;
  }

  // SIGTERM, then waits (at most 60 s); the description of how it ended.
  std::string Stop() {
    if (!exited_) {
      ::kill(pid_, SIGTERM);
      for (int i = 0; i < 600 && Alive(); ++i) {
        std::this_thread::sleep_for(std::chrono::milliseconds(100));
      }
    }
    if (!exited_) return "still running 60 s after SIGTERM";
    return Describe();
  }
  std::string Describe() const {
    if (WIFEXITED(status_)) return absl::StrCat("exit ", WEXITSTATUS(status_));
    if (WIFSIGNALED(status_))
      return absl::StrCat("killed by signal ", WTERMSIG(status_));
    return "ended";
  }
  bool CleanExit() const {
    return exited_ && WIFEXITED(status_) && WEXITSTATUS(status_) == 0;
  }

 private:
  ServerChild() = default;
  pid_t pid_ = -1;
  int stdout_fd_ = -1;
  bool exited_ = false;
  int status_ = 0;
  std::string address_;
  int metrics_port_ = 0;
};

const std::vector<v1::Frame>& Frames() { return bench::SyntheticProtoFrames(); }

std::unique_ptr<v1::Discern::Stub> NewStub(const std::string& address) {
  static std::atomic<int> unique{0};
  grpc::ChannelArguments args;
  args.SetMaxReceiveMessageSize(64 << 20);
  args.SetInt("discern.bench.unique", unique++);  // a connection per stub
  return v1::Discern::NewStub(grpc::CreateCustomChannel(
      address, grpc::InsecureChannelCredentials(), args));
}

v1::AnalyzeOptions AnalysisOptions(v1::StreamMode mode) {
  v1::AnalyzeOptions o;
  for (v1::Pipeline p : GetFlags().pipelines) o.add_pipelines(p);
  o.set_stream_mode(mode);
  return o;
}

// Registers a structure (structure discovery) of the first frame as a model,
// so that every analysis also runs recognition: the best ranked one with
// enough texture (ranks 0..9 tried). Returns the last gRPC error ("" = ok).
std::string RegisterOneModel(const std::string& address) {
  auto stub = NewStub(address);
  std::string error;
  for (uint32_t rank = 0; rank < 10; ++rank) {
    v1::RegisterObjectRequest request;
    request.set_label("soak_structure");
    *request.mutable_from_structure()->mutable_frame() = Frames()[0];
    request.mutable_from_structure()->mutable_options()->add_pipelines(
        v1::PIPELINE_STRUCTURE_DISCOVERY);
    request.mutable_from_structure()->set_structure_rank(rank);
    v1::RegisterObjectResponse response;
    grpc::ClientContext context;
    const grpc::Status s = stub->RegisterObject(&context, request, &response);
    if (s.ok()) return "";
    error = absl::StrCat(s.error_code(), " ", s.error_message());
  }
  return error;
}

struct StreamStats {
  int64_t sent = 0;
  int64_t results = 0;
  int64_t error_results = 0;
  int64_t dropped_reported = 0;
  std::vector<double> latency_ms;  // analysed frames: send -> result
  std::string failure;             // a call that did not end OK
};

// One StreamAnalyze call on its own channel: sends frames until `until` (or
// `max_frames`, 0 = no limit), `fps` per second (0 = as fast as the server
// takes them: a new frame as soon as fewer than `max_in_flight` are
// unanswered, which keeps the stream's worker busy while the end of the run
// waits for a few frames only), then half-closes and reads every result.
void RunStreamCall(const std::string& address, v1::StreamMode mode,
                   Clock::time_point until, double fps, int max_frames,
                   int max_in_flight, const std::string& id_prefix,
                   StreamStats* stats) {
  auto stub = NewStub(address);
  grpc::ClientContext context;
  auto stream = stub->StreamAnalyze(&context);
  std::mutex mu;
  std::condition_variable answered;
  std::map<std::string, Clock::time_point> pending;  // sent, not yet answered
  std::thread reader([&] {
    v1::StreamAnalyzeResponse r;
    while (stream->Read(&r)) {
      const Clock::time_point now = Clock::now();
      std::lock_guard<std::mutex> lock(mu);
      ++stats->results;
      if (r.result().has_error()) ++stats->error_results;
      stats->dropped_reported += r.result().dropped_frame_ids_size();
      for (const std::string& id : r.result().dropped_frame_ids()) {
        pending.erase(id);
      }
      auto it = pending.find(r.result().frame_id());
      if (it != pending.end()) {
        stats->latency_ms.push_back(
            std::chrono::duration<double, std::milli>(now - it->second)
                .count());
        pending.erase(it);
      }
      answered.notify_all();
    }
    std::lock_guard<std::mutex> lock(mu);
    pending.clear();
    answered.notify_all();
  });
  const Clock::time_point start = Clock::now();
  for (int i = 0; (max_frames == 0 || i < max_frames) && Clock::now() < until;
       ++i) {
    if (fps > 0) {
      std::this_thread::sleep_until(start + SecondsDuration(i / fps));
    }
    v1::StreamAnalyzeRequest request;
    *request.mutable_frame() = Frames()[i % Frames().size()];
    const std::string id = absl::StrCat(id_prefix, "-", i);
    request.mutable_frame()->set_frame_id(id);
    if (i == 0) *request.mutable_options() = AnalysisOptions(mode);
    {
      std::unique_lock<std::mutex> lock(mu);
      if (max_in_flight > 0) {
        answered.wait_until(lock, until, [&] {
          return static_cast<int>(pending.size()) < max_in_flight;
        });
        if (static_cast<int>(pending.size()) >= max_in_flight) break;
      }
      pending[id] = Clock::now();
    }
    if (!stream->Write(request)) break;
    std::lock_guard<std::mutex> lock(mu);
    ++stats->sent;
  }
  stream->WritesDone();
  reader.join();
  const grpc::Status s = stream->Finish();
  if (!s.ok()) {
    stats->failure = absl::StrCat(s.error_code(), " ", s.error_message());
  }
}

// A server child with `workers` workers and one registered model, or null
// after marking the benchmark skipped with the reason.
std::unique_ptr<ServerChild> StartServerWithModel(int workers,
                                                  benchmark::State& state) {
  std::string error;
  std::unique_ptr<ServerChild> server = ServerChild::Start(workers, &error);
  if (server == nullptr) {
    state.SkipWithError(error.c_str());
    return nullptr;
  }
  if (const std::string e = RegisterOneModel(server->address()); !e.empty()) {
    state.SkipWithError(("RegisterObject failed: " + e).c_str());
    return nullptr;
  }
  return server;
}

void BM_Soak(benchmark::State& state) {
  const Flags& flags = GetFlags();
  if (Frames().empty()) {
    state.SkipWithError("no synthetic frames");
    return;
  }
  for (auto _ : state) {
    std::unique_ptr<ServerChild> server = StartServerWithModel(
        static_cast<int>(std::max(2u, std::thread::hardware_concurrency())),
        state);
    if (server == nullptr) return;
    const Clock::time_point start = Clock::now();
    const Clock::time_point until = start + SecondsDuration(flags.soak_seconds);
    std::vector<StreamStats> stats(flags.soak_streams);
    std::vector<std::thread> streams;
    for (int s = 0; s < flags.soak_streams; ++s) {
      streams.emplace_back([&, s] {
        for (int call = 0; Clock::now() < until; ++call) {
          RunStreamCall(server->address(), v1::STREAM_MODE_LOSSLESS, until, 0,
                        flags.soak_frames_per_call, /*max_in_flight=*/2,
                        absl::StrCat("s", s, "c", call), &stats[s]);
          if (!stats[s].failure.empty()) return;
        }
      });
    }
    // Samples: seconds since start, RSS MB, results so far.
    std::vector<std::pair<double, double>> samples;
    std::printf("soak: %d LOSSLESS streams, %d frames per call, %.0f s\n",
                flags.soak_streams, flags.soak_frames_per_call,
                flags.soak_seconds);
    std::printf("%8s %10s\n", "t_s", "rss_mb");
    bool crashed = false;
    for (double next = 0; Clock::now() < until; next += flags.sample_seconds) {
      std::this_thread::sleep_until(start + SecondsDuration(next));
      if (!server->Alive()) {
        crashed = true;
        break;
      }
      const double t = Seconds(Clock::now() - start);
      const double rss = server->RssMb();
      samples.emplace_back(t, rss);
      std::printf("%8.1f %10.1f\n", t, rss);
      std::fflush(stdout);
    }
    for (std::thread& t : streams) t.join();
    const double elapsed = Seconds(Clock::now() - start);
    if (crashed || !server->Alive()) {
      state.SkipWithError(
          ("server died during the soak: " + server->Describe()).c_str());
      return;
    }
    const double final_rss = server->RssMb();
    samples.emplace_back(elapsed, final_rss);
    int64_t results = 0, errors = 0;
    std::string failures;
    for (const StreamStats& s : stats) {
      results += s.results;
      errors += s.error_results;
      if (!s.failure.empty()) failures += s.failure + "; ";
    }
    const std::string stopped = server->Stop();
    // RSS at the end of the warm-up (the first sample at or after it), the
    // growth to the end and the slope of the samples after the warm-up.
    size_t warm = 0;
    while (warm + 1 < samples.size() &&
           samples[warm].first < flags.warmup_seconds) {
      ++warm;
    }
    double sx = 0, sy = 0, sxx = 0, sxy = 0;
    const double n = static_cast<double>(samples.size() - warm);
    double peak = 0;
    for (size_t i = warm; i < samples.size(); ++i) {
      const double x = samples[i].first / 60.0, y = samples[i].second;
      sx += x, sy += y, sxx += x * x, sxy += x * y;
      peak = std::max(peak, y);
    }
    const double denom = n * sxx - sx * sx;
    const double slope = denom > 0 ? (n * sxy - sx * sy) / denom : 0.0;
    std::printf(
        "soak: %lld results (%lld error results) in %.0f s = %.2f frames/s; "
        "rss at %.0f s %.1f MB, end %.1f MB, peak after warm-up %.1f MB, "
        "growth %.1f MB, slope %.3f MB/min; server %s%s%s\n",
        static_cast<long long>(results), static_cast<long long>(errors),
        elapsed, results / elapsed, samples[warm].first, samples[warm].second,
        final_rss, peak, final_rss - samples[warm].second, slope,
        stopped.c_str(),
        failures.empty() ? "" : "; stream failures: ", failures.c_str());
    state.counters["frames"] = static_cast<double>(results);
    state.counters["frames_per_s"] = results / elapsed;
    state.counters["error_results"] = static_cast<double>(errors);
    state.counters["rss_warm_mb"] = samples[warm].second;
    state.counters["rss_end_mb"] = final_rss;
    state.counters["rss_peak_mb"] = peak;
    state.counters["growth_mb"] = final_rss - samples[warm].second;
    state.counters["slope_mb_per_min"] = slope;
    if (!failures.empty() || errors > 0 || !server->CleanExit()) {
      state.SkipWithError(("soak failed: " + stopped + " " + failures).c_str());
    }
  }
}
BENCHMARK(BM_Soak)->Iterations(1)->Unit(benchmark::kSecond)->UseRealTime();

void BM_Overload(benchmark::State& state) {
  const Flags& flags = GetFlags();
  if (Frames().empty()) {
    state.SkipWithError("no synthetic frames");
    return;
  }
  const int cores =
      static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  const int stream_count = 4 * cores;
  for (auto _ : state) {
    std::unique_ptr<ServerChild> server = StartServerWithModel(cores, state);
    if (server == nullptr) return;
    const Clock::time_point start = Clock::now();
    const Clock::time_point until =
        start + SecondsDuration(flags.overload_seconds);
    std::vector<StreamStats> stats(stream_count);
    std::vector<std::thread> streams;
    for (int s = 0; s < stream_count; ++s) {
      streams.emplace_back([&, s] {
        RunStreamCall(server->address(), v1::STREAM_MODE_REAL_TIME, until,
                      flags.overload_fps, 0, 0, absl::StrCat("s", s),
                      &stats[s]);
      });
    }
    double peak_rss = 0;
    std::printf("overload: server rss (MB) every 10 s:");
    for (int tick = 0; Clock::now() < until && server->Alive(); ++tick) {
      const double rss = server->RssMb();
      peak_rss = std::max(peak_rss, rss);
      if (tick % 10 == 0) std::printf(" %.0f", rss);
      std::fflush(stdout);
      std::this_thread::sleep_for(std::chrono::seconds(1));
    }
    std::printf("\n");
    for (std::thread& t : streams) t.join();
    const double elapsed = Seconds(Clock::now() - start);
    if (!server->Alive()) {
      state.SkipWithError(
          ("server died during the overload: " + server->Describe()).c_str());
      return;
    }
    const double server_drops = server->Metric("discern_dropped_frames_total");
    std::printf(
        "overload: %d REAL_TIME streams (4 x %d cores), %.0f frames/s each, "
        "%.0f s, server workers %d\n",
        stream_count, cores, flags.overload_fps, flags.overload_seconds, cores);
    std::printf("%7s %7s %7s %8s %8s %8s %9s %9s  %s\n", "stream", "sent",
                "sent/s", "results", "errors", "dropped", "p50_ms", "p99_ms",
                "end");
    int64_t sent = 0, results = 0, errors = 0, dropped = 0;
    std::vector<double> all, medians;
    std::string failures;
    int64_t unaccounted = 0;
    for (int s = 0; s < stream_count; ++s) {
      const StreamStats& st = stats[s];
      sent += st.sent;
      results += st.results;
      errors += st.error_results;
      dropped += st.dropped_reported;
      unaccounted += st.sent - st.results - st.dropped_reported;
      all.insert(all.end(), st.latency_ms.begin(), st.latency_ms.end());
      medians.push_back(Percentile(st.latency_ms, 0.5));
      if (!st.failure.empty()) failures += st.failure + "; ";
      std::printf("%7d %7lld %7.1f %8lld %8lld %8lld %9.0f %9.0f  %s\n", s,
                  static_cast<long long>(st.sent), st.sent / elapsed,
                  static_cast<long long>(st.results),
                  static_cast<long long>(st.error_results),
                  static_cast<long long>(st.dropped_reported),
                  Percentile(st.latency_ms, 0.5),
                  Percentile(st.latency_ms, 0.99),
                  st.failure.empty() ? "OK" : st.failure.c_str());
    }
    const bool healthy = server->Metric("discern_active_streams") == 0;
    const std::string stopped = server->Stop();
    std::printf(
        "overload: sent %lld, analysed %lld (%.2f frames/s), dropped %lld "
        "(server counter %.0f), unaccounted %lld, error results %lld; "
        "latency p50 %.0f ms, p99 %.0f ms, max %.0f ms; median of stream "
        "medians %.0f ms; server peak rss %.1f MB; server %s\n",
        static_cast<long long>(sent), static_cast<long long>(results),
        results / elapsed, static_cast<long long>(dropped), server_drops,
        static_cast<long long>(unaccounted), static_cast<long long>(errors),
        Percentile(all, 0.5), Percentile(all, 0.99), Percentile(all, 1.0),
        Percentile(medians, 0.5), peak_rss, stopped.c_str());
    state.counters["streams"] = stream_count;
    state.counters["sent"] = static_cast<double>(sent);
    state.counters["analysed"] = static_cast<double>(results);
    state.counters["dropped"] = static_cast<double>(dropped);
    state.counters["server_dropped"] = server_drops;
    state.counters["p50_ms"] = Percentile(all, 0.5);
    state.counters["p99_ms"] = Percentile(all, 0.99);
    state.counters["rss_peak_mb"] = peak_rss;
    if (!failures.empty() || errors > 0 || unaccounted != 0 ||
        server_drops != static_cast<double>(dropped) || !healthy ||
        !server->CleanExit()) {
      state.SkipWithError(absl::StrCat("overload check failed: ", failures,
                                       " unaccounted ", unaccounted,
                                       " server drops ", server_drops,
                                       " healthy ", healthy, " ", stopped)
                              .c_str());
    }
  }
}
BENCHMARK(BM_Overload)->Iterations(1)->Unit(benchmark::kSecond)->UseRealTime();

// --name=value flags of this binary (after Google Benchmark took its own).
bool ParseFlags(int argc, char** argv) {
  Flags& f = GetFlags();
  for (int i = 1; i < argc; ++i) {
    const std::string arg = argv[i];
    const size_t eq = arg.find('=');
    const std::string name = arg.substr(0, eq);
    const std::string value = eq == std::string::npos ? "" : arg.substr(eq + 1);
    bool ok = false;
    if (name == "--soak_seconds") ok = absl::SimpleAtod(value, &f.soak_seconds);
    if (name == "--warmup_seconds")
      ok = absl::SimpleAtod(value, &f.warmup_seconds);
    if (name == "--sample_seconds")
      ok = absl::SimpleAtod(value, &f.sample_seconds) && f.sample_seconds > 0;
    if (name == "--soak_streams")
      ok = absl::SimpleAtoi(value, &f.soak_streams) && f.soak_streams > 0;
    if (name == "--soak_frames_per_call")
      ok = absl::SimpleAtoi(value, &f.soak_frames_per_call) &&
           f.soak_frames_per_call > 0;
    if (name == "--overload_seconds")
      ok = absl::SimpleAtod(value, &f.overload_seconds);
    if (name == "--overload_fps")
      ok = absl::SimpleAtod(value, &f.overload_fps) && f.overload_fps > 0;
    if (name == "--pipelines") {
      f.pipelines.clear();
      ok = true;
      for (absl::string_view p : absl::StrSplit(value, ',')) {
        if (p == "structure") {
          f.pipelines.push_back(v1::PIPELINE_STRUCTURE_DISCOVERY);
        } else if (p == "tabletop") {
          f.pipelines.push_back(v1::PIPELINE_TABLETOP);
        } else if (p == "hough") {
          f.pipelines.push_back(v1::PIPELINE_HOUGH_MEAN_SHIFT);
        } else {
          ok = false;
        }
      }
    }
    if (name == "--server") {
      f.server = value;
      ok = !value.empty();
    }
    if (!ok) {
      std::fprintf(stderr, "soak_bench: bad or unknown flag %s\n", argv[i]);
      return false;
    }
  }
  return true;
}

}  // namespace
}  // namespace discern::server

int main(int argc, char** argv) {
  ::signal(SIGPIPE, SIG_IGN);
  benchmark::Initialize(&argc, argv);
  if (!discern::server::ParseFlags(argc, argv)) return 2;
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
