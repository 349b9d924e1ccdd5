// File: server/discern_service.cc

#include "server/discern_service.h"

#include <algorithm>
#include <chrono>
#include <deque>
#include <limits>
#include <utility>

#include "absl/strings/match.h"
#include "absl/strings/str_cat.h"
#include "absl/time/clock.h"
#include "core/common/cancel.h"
#include "core/common/status_macros.h"
#include "grpcpp/support/proto_buffer_reader.h"
#include "server/logging.h"
#include "server/proto_conversions.h"
#include "server/request_path.h"
#include "server/result_size.h"
#include "server/status_conversions.h"

namespace discern::server {
namespace {

using pipeline::CancelToken;

absl::Time DeadlineOf(const grpc::CallbackServerContext* context) {
  const auto deadline = context->deadline();
  if (deadline >= std::chrono::system_clock::time_point::max() -
                      std::chrono::hours(24 * 365)) {
    return absl::InfiniteFuture();
  }
  return absl::FromChrono(deadline);
}

double MsSince(absl::Time start) {
  return absl::ToDoubleMilliseconds(absl::Now() - start);
}

// The creation time the model store holds for model `id` (0 when it has
// none).
absl::StatusOr<int64_t> CreatedUnixMs(const pipeline::Pipeline& p, int64_t id) {
  DISCERN_ASSIGN_OR_RETURN(std::vector<store::ModelSummary> models,
                           p.ListObjects());
  for (const store::ModelSummary& m : models)
    if (m.id == id) return m.created_unix_ms;
  return 0;
}

// Decode -> pipeline -> encode for one frame, with the server's own stages
// timed around the pipeline's: "decode", the pipeline's stages, "pipeline" (the
// core's total), "encode", "total".
absl::Status AnalyzeFrame(const pipeline::Pipeline& p,
                          const v1::Frame& frame_proto,
                          const pipeline::PipelineOptions& options,
                          const CancelToken& token, Metrics* metrics,
                          v1::AnalyzeResult* result) {
  const absl::Time start = absl::Now();
  DISCERN_RETURN_IF_ERROR(token.Check("decode"));
  std::vector<std::string> warnings;
  DISCERN_ASSIGN_OR_RETURN(
      RgbdFrame frame, DecodeFrame(frame_proto, options, "frame", &warnings));
  const double decode_ms = MsSince(start);
  DISCERN_ASSIGN_OR_RETURN(pipeline::SceneResult scene,
                           p.Analyze(frame, options, &token));
  scene.warnings.insert(scene.warnings.begin(), warnings.begin(),
                        warnings.end());
  const absl::Time encode_start = absl::Now();
  std::vector<StageTiming> timings;
  timings.push_back({"decode", decode_ms});
  for (StageTiming& t : scene.timings) {
    timings.push_back(t.stage == "total" ? StageTiming{"pipeline", t.ms}
                                         : std::move(t));
  }
  scene.timings.clear();
  DISCERN_RETURN_IF_ERROR(SceneResultToProto(scene, result));
  timings.push_back({"encode", MsSince(encode_start)});
  timings.push_back({"total", MsSince(start)});
  for (const StageTiming& t : timings) {
    v1::StageTiming* out = result->add_timings();
    out->set_stage(t.stage);
    out->set_ms(t.ms);
    metrics->ObserveStage(t.stage, t.ms);
  }
  return absl::OkStatus();
}

// `message` serialized into `out`; kInternal if it cannot be (results are
// kept below the send limit, see FitResultToSize).
absl::Status SerializeResponse(const google::protobuf::Message& message,
                               grpc::ByteBuffer* out) {
  if (message.ByteSizeLong() > static_cast<size_t>(INT32_MAX)) {
    return absl::InternalError(absl::StrCat(
        "response of ", message.ByteSizeLong(), " bytes cannot be serialized"));
  }
  bool own_buffer = false;
  const grpc::Status s = grpc::GenericSerialize<grpc::ProtoBufferWriter,
                                                google::protobuf::Message>(
      message, out, &own_buffer);
  if (!s.ok()) {
    return absl::InternalError(
        absl::StrCat("response cannot be serialized: ", s.error_message()));
  }
  return absl::OkStatus();
}

// A unary reactor whose cancellation reaches the work through a shared
// CancelToken.
class UnaryReactor : public grpc::ServerUnaryReactor {
 public:
  explicit UnaryReactor(absl::Time deadline)
      : token_(std::make_shared<CancelToken>(deadline)) {}
  void OnCancel() override { token_->Cancel(); }
  void OnDone() override { delete this; }
  std::shared_ptr<CancelToken> token() const { return token_; }

 private:
  std::shared_ptr<CancelToken> token_;
};

// "ipv4:10.0.0.7:51234" -> "ipv4:10.0.0.7", "ipv6:[::1]:5000" -> "ipv6:[::1]";
// other peer forms (unix sockets) stay whole.
std::string PeerAddress(const std::string& peer) {
  if (absl::StartsWith(peer, "ipv4:") || absl::StartsWith(peer, "ipv6:")) {
    const size_t colon = peer.rfind(':');
    if (colon > 5) return peer.substr(0, colon);
  }
  return peer;
}

class RejectedStream
    : public grpc::ServerBidiReactor<grpc::ByteBuffer, grpc::ByteBuffer> {
 public:
  explicit RejectedStream(const grpc::Status& status) { Finish(status); }
  void OnDone() override { delete this; }
};

}  // namespace

absl::Status Validate(const ServiceOptions& o) {
  if (o.worker_threads < 1)
    return absl::InvalidArgumentError("worker_threads: must be >= 1");
  if (o.max_concurrent_analyses < 1)
    return absl::InvalidArgumentError("max_concurrent_analyses: must be >= 1");
  if (o.max_streams < 1)
    return absl::InvalidArgumentError("max_streams: must be >= 1");
  if (o.max_streams_per_peer < 0)
    return absl::InvalidArgumentError("max_streams_per_peer: must be >= 0");
  if (!(o.stream_first_message_timeout_s >= 0.0))
    return absl::InvalidArgumentError(
        "stream_first_message_timeout_s: must be >= 0");
  if (!(o.stream_idle_timeout_s >= 0.0))
    return absl::InvalidArgumentError("stream_idle_timeout_s: must be >= 0");
  if (o.default_queued_frames < 1)
    return absl::InvalidArgumentError("default_queued_frames: must be >= 1");
  if (o.max_queued_frames < o.default_queued_frames) {
    return absl::InvalidArgumentError(
        "max_queued_frames: must be >= default_queued_frames");
  }
  for (const std::string& t : o.tokens) {
    if (t.empty())
      return absl::InvalidArgumentError(
          "tokens: an empty token is not allowed");
  }
  return absl::OkStatus();
}

// --- StreamAnalyze
// ---------------------------------------------------------------------------------------------

class StreamReactor
    : public grpc::ServerBidiReactor<grpc::ByteBuffer, grpc::ByteBuffer> {
 public:
  StreamReactor(DiscernService* service, grpc::CallbackServerContext* context)
      : service_(service),
        token_(DeadlineOf(context)),
        peer_(context->peer()),
        peer_address_(PeerAddress(peer_)) {
    service_->metrics_->AddActiveStreams(1);
    absl::MutexLock lock(&mu_);
    read_in_flight_ = true;
    StartRead(&read_bytes_);
  }

  ~StreamReactor() override {
    service_->metrics_->AddQueueDepth(-static_cast<int64_t>(queue_.size()));
    service_->metrics_->AddActiveStreams(-1);
    service_->Unregister(this);
  }

  void OnReadDone(bool ok) override {
    // Parsed before the lock is taken: read_bytes_ is not touched until the
    // next StartRead, which needs the lock.
    v1::StreamAnalyzeRequest request;
    absl::Status parsed;
    if (ok) {
      parsed = ParseRequest(read_bytes_, "StreamAnalyze", peer_, &request);
      read_bytes_.Clear();
    }
    absl::MutexLock lock(&mu_);
    read_in_flight_ = false;
    if (!ok) {
      reads_done_ = true;
      MaybeFinishLocked();
      return;
    }
    if (cancelled_ || finished_) return;
    ++messages_;
    last_activity_ = absl::Now();
    Pending pending;
    pending.received = absl::Now();
    if (!parsed.ok()) {
      // An error result (empty frame_id) and the stream goes on; this message
      // does not count as the stream's first (its options are unknown).
      pending.error = absl::InvalidArgumentError(absl::StrCat(
          parsed.message(), " (message ", messages_, " of the stream)"));
      pending.options = options_;
      EnqueueLocked(std::move(pending));
      return;
    }
    StreamMessage message = ReceiveStreamMessage(&request);
    pending.frame = std::move(message.frame);
    pending.error = std::move(message.error);
    if (first_) {
      first_ = false;
      real_time_ = request.options().stream_mode() == v1::STREAM_MODE_REAL_TIME;
      const int asked = static_cast<int>(
          std::min<uint32_t>(request.options().max_queued_frames(), 1u << 20));
      capacity_ = asked == 0
                      ? service_->options_.default_queued_frames
                      : std::min(asked, service_->options_.max_queued_frames);
    }
    if (message.options.has_value()) {
      // Valid options replace the stream's from this frame on (invalid ones
      // failed this frame and leave them).
      options_ = std::make_shared<const pipeline::PipelineOptions>(
          *std::move(message.options));
    }
    pending.options = options_;
    EnqueueLocked(std::move(pending));
  }

  void OnWriteDone(bool ok) override {
    absl::MutexLock lock(&mu_);
    writing_ = false;
    last_activity_ = absl::Now();
    if (!out_.empty()) out_.pop_front();
    if (!ok) {  // the client is gone
      cancelled_ = true;
      token_.Cancel();
      out_.clear();
    }
    MaybeWriteLocked();
    MaybeScheduleLocked();
    MaybeReadLocked();
    MaybeFinishLocked();
  }

  void OnCancel() override {
    token_.Cancel();
    absl::MutexLock lock(&mu_);
    cancelled_ = true;
    service_->metrics_->AddQueueDepth(-static_cast<int64_t>(queue_.size()));
    queue_.clear();
    MaybeFinishLocked();
  }

  void OnDone() override { Release(); }

  // Server shutdown: stop reading, finish what is queued, end the stream.
  void Drain() {
    absl::MutexLock lock(&mu_);
    draining_ = true;
    MaybeFinishLocked();
  }

  // Called by the service's watchdog: ends the stream (DEADLINE_EXCEEDED)
  // when no first message came within stream_first_message_timeout_s, or when
  // the server has waited stream_idle_timeout_s for the client's next message
  // with nothing queued, being analysed or being written.
  void CheckTimeouts(absl::Time now) {
    const ServiceOptions& o = service_->options_;
    absl::MutexLock lock(&mu_);
    if (finished_ || timed_out_ || reads_done_ || draining_ || cancelled_ ||
        !read_in_flight_) {
      return;
    }
    if (messages_ == 0) {
      if (o.stream_first_message_timeout_s > 0.0 &&
          now - opened_ > absl::Seconds(o.stream_first_message_timeout_s)) {
        TimeOutLocked(absl::StrCat(
            "no message within stream_first_message_timeout_s (",
            o.stream_first_message_timeout_s, " s) of the stream's start"));
      }
      return;
    }
    if (o.stream_idle_timeout_s > 0.0 && queue_.empty() && !processing_ &&
        out_.empty() && !writing_ &&
        now - last_activity_ > absl::Seconds(o.stream_idle_timeout_s)) {
      TimeOutLocked(absl::StrCat("no message for stream_idle_timeout_s (",
                                 o.stream_idle_timeout_s, " s)"));
    }
  }

  const std::string& peer_address() const { return peer_address_; }

 private:
  struct Pending {
    v1::Frame frame;
    std::shared_ptr<const pipeline::PipelineOptions> options;
    absl::Status error;  // the message or its options were invalid
    absl::Time received;
  };

  void TimeOutLocked(std::string why) ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_) {
    timed_out_ = true;
    timeout_message_ = absl::StrCat(why, "; stream closed");
    LogRateLimited(LogLevel::kInfo, "stream_timed_out",
                   {{"peer", peer_.substr(0, 128)},
                    {"messages", messages_},
                    {"reason", why}});
    service_->metrics_->CountRequest(
        "StreamAnalyze", static_cast<int>(grpc::StatusCode::DEADLINE_EXCEEDED));
    MaybeFinishLocked();
  }

  // Queues a received message (REAL_TIME: in place of the waiting one, which
  // is counted as dropped), then schedules and reads on.
  void EnqueueLocked(Pending pending) ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_) {
    if (real_time_ && !queue_.empty()) {
      // Keep only the newest waiting frame; the replaced one is reported in the
      // next result.
      ++dropped_count_;
      dropped_ids_.push_back(
          std::move(*queue_.back().frame.mutable_frame_id()));
      if (dropped_ids_.size() > kMaxReportedDroppedFrameIds)
        dropped_ids_.pop_front();
      queue_.pop_back();
      service_->metrics_->AddDroppedFrames(1);
      service_->metrics_->AddQueueDepth(-1);
    }
    queue_.push_back(std::move(pending));
    service_->metrics_->AddQueueDepth(1);
    MaybeScheduleLocked();
    MaybeReadLocked();
  }

  void Release() {
    if (refs_.fetch_sub(1) == 1) delete this;
  }

  void MaybeReadLocked() ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_) {
    if (read_in_flight_ || reads_done_ || draining_ || cancelled_ || finished_)
      return;
    // LOSSLESS: stop reading while the queue is full (back-pressure).
    // REAL_TIME: always read (and replace).
    if (!real_time_ && static_cast<int>(queue_.size()) >= capacity_) return;
    read_in_flight_ = true;
    StartRead(&read_bytes_);
  }

  void MaybeScheduleLocked() ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_) {
    if (processing_ || queue_.empty() || cancelled_ || finished_) return;
    if (static_cast<int>(out_.size()) > capacity_)
      return;  // results not read by the client hold us back
    processing_ = true;
    refs_.fetch_add(1);
    if (!service_->pool_.Submit([this] { Process(); })) {
      processing_ = false;
      refs_.fetch_sub(1);
      cancelled_ = true;
    }
  }

  void MaybeWriteLocked() ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_) {
    if (writing_ || out_.empty() || cancelled_ || finished_) return;
    writing_ = true;
    StartWrite(&out_.front());
  }

  void MaybeFinishLocked() ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_) {
    if (finished_ || processing_ || writing_) return;
    if (timed_out_) {
      finished_ = true;
      Finish(
          grpc::Status(grpc::StatusCode::DEADLINE_EXCEEDED, timeout_message_));
      return;
    }
    if (cancelled_) {
      finished_ = true;
      Finish(grpc::Status(grpc::StatusCode::CANCELLED, "stream cancelled"));
      return;
    }
    if (!(reads_done_ || draining_) || !queue_.empty() || !out_.empty()) return;
    finished_ = true;
    Finish(reads_done_ ? grpc::Status::OK
                       : grpc::Status(grpc::StatusCode::UNAVAILABLE,
                                      "server shutting down; stream ended"));
  }

  void Process() {
    Pending pending;
    {
      absl::MutexLock lock(&mu_);
      if (queue_.empty()) {
        processing_ = false;
        MaybeFinishLocked();
      } else {
        pending = std::move(queue_.front());
        queue_.pop_front();
        service_->metrics_->AddQueueDepth(-1);
        MaybeReadLocked();
      }
    }
    if (pending.options != nullptr || !pending.error.ok()) {
      v1::StreamAnalyzeResponse response;
      v1::AnalyzeResult* result = response.mutable_result();
      absl::Status status = pending.error;
      const pipeline::Pipeline* p = service_->pipeline_.load();
      if (status.ok()) {
        status = p == nullptr
                     ? absl::UnavailableError("server is not ready")
                     : AnalyzeFrame(*p, pending.frame, *pending.options, token_,
                                    service_->metrics_, result);
      }
      if (!status.ok()) {
        result->Clear();
        ToFrameError(status, result->mutable_error());
        Log(LogLevel::kDebug, "frame_error",
            {{"frame_id", pending.frame.frame_id()},
             {"code", GrpcCodeName(static_cast<int>(status.code()))},
             {"message", ClientErrorMessage(status.message())}});
      }
      result->set_frame_id(pending.frame.frame_id());
      result->set_timestamp_ns(pending.frame.timestamp_ns());
      service_->metrics_->CountRequest("StreamAnalyze",
                                       static_cast<int>(status.code()));
      service_->metrics_->ObserveLatency("StreamAnalyze",
                                         MsSince(pending.received));
      uint64_t dropped_count = 0;
      std::deque<std::string> dropped_ids;
      {
        absl::MutexLock lock(&mu_);
        dropped_count = std::exchange(dropped_count_, 0);
        dropped_ids.swap(dropped_ids_);
      }
      result->set_dropped_frames_before(
          static_cast<uint32_t>(std::min<uint64_t>(
              dropped_count, std::numeric_limits<uint32_t>::max())));
      for (std::string& id : dropped_ids)
        result->add_dropped_frame_ids(std::move(id));
      FitResultToSize(service_->options_.max_send_message_bytes, result);
      grpc::ByteBuffer bytes;
      const absl::Status serialized = SerializeResponse(response, &bytes);
      if (!serialized.ok()) {
        Log(LogLevel::kError, "result_not_serialized",
            {{"message", std::string(serialized.message())}});
      }
      absl::MutexLock lock(&mu_);
      if (!cancelled_ && serialized.ok()) out_.push_back(std::move(bytes));
      processing_ = false;
      MaybeWriteLocked();
      MaybeScheduleLocked();
      MaybeReadLocked();
      MaybeFinishLocked();
    }
    Release();
  }

  DiscernService* const service_;
  CancelToken token_;
  const std::string peer_;
  const std::string peer_address_;  // PeerAddress(peer_)
  const absl::Time opened_ = absl::Now();
  std::atomic<int> refs_{
      1};  // gRPC's (released in OnDone) + one per scheduled Process

  absl::Mutex mu_;
  // Filled by the read in flight; read and cleared by OnReadDone before it
  // takes the lock (no read is in flight then).
  grpc::ByteBuffer read_bytes_;
  int64_t messages_ ABSL_GUARDED_BY(mu_) = 0;  // messages received
  std::deque<Pending> queue_ ABSL_GUARDED_BY(mu_);
  // Serialized StreamAnalyzeResponses; the front is being written when
  // writing_.
  std::deque<grpc::ByteBuffer> out_ ABSL_GUARDED_BY(mu_);
  // REAL_TIME: frames replaced since the last result, and the ids of the last
  // kMaxReportedDroppedFrameIds of them (each at most kMaxFrameIdBytes).
  uint64_t dropped_count_ ABSL_GUARDED_BY(mu_) = 0;
  std::deque<std::string> dropped_ids_ ABSL_GUARDED_BY(mu_);
  std::shared_ptr<const pipeline::PipelineOptions> options_ ABSL_GUARDED_BY(
      mu_) = std::make_shared<const pipeline::PipelineOptions>();
  bool first_ ABSL_GUARDED_BY(mu_) = true;
  bool real_time_ ABSL_GUARDED_BY(mu_) = false;
  int capacity_ ABSL_GUARDED_BY(mu_) = 1;
  bool read_in_flight_ ABSL_GUARDED_BY(mu_) = false;
  bool reads_done_ ABSL_GUARDED_BY(mu_) = false;
  bool writing_ ABSL_GUARDED_BY(mu_) = false;
  bool processing_ ABSL_GUARDED_BY(mu_) = false;
  bool cancelled_ ABSL_GUARDED_BY(mu_) = false;
  bool draining_ ABSL_GUARDED_BY(mu_) = false;
  bool finished_ ABSL_GUARDED_BY(mu_) = false;
  // The last message received or result written (idle timeout).
  absl::Time last_activity_ ABSL_GUARDED_BY(mu_) = absl::Now();
  bool timed_out_ ABSL_GUARDED_BY(mu_) = false;
  std::string timeout_message_ ABSL_GUARDED_BY(mu_);
};

// --- The service
// -----------------------------------------------------------------------------------------------

DiscernService::DiscernService(const ServiceOptions& options, Metrics* metrics)
    : options_(options), metrics_(metrics), pool_(options.worker_threads) {
  if (options_.stream_first_message_timeout_s > 0.0 ||
      options_.stream_idle_timeout_s > 0.0) {
    watchdog_ = std::thread([this] { WatchStreams(); });
  }
}

DiscernService::~DiscernService() {
  Stop();
  // The last streams unregister on gRPC's threads before the server's
  // shutdown returns; taking the registry lock once orders those erasures
  // before the registry is destroyed, for this thread and for TSan.
  absl::MutexLock lock(&streams_mu_);
}

void DiscernService::WatchStreams() {
  // A tenth of the shorter timeout, within [50 ms, 1 s]: a stream ends at most
  // that much after its limit.
  double shortest = 1e9;
  for (double t : {options_.stream_first_message_timeout_s,
                   options_.stream_idle_timeout_s}) {
    if (t > 0.0) shortest = std::min(shortest, t);
  }
  const absl::Duration period =
      absl::Seconds(std::clamp(shortest / 10.0, 0.05, 1.0));
  while (!stop_watchdog_.WaitForNotificationWithTimeout(period)) {
    const absl::Time now = absl::Now();
    // Under the registry lock, as Drain, so that no stream is deleted
    // meanwhile.
    absl::MutexLock lock(&streams_mu_);
    for (StreamReactor* s : streams_) s->CheckTimeouts(now);
  }
}

void DiscernService::SetPipeline(const pipeline::Pipeline* pipeline) {
  pipeline_.store(pipeline);
}

void DiscernService::BeginShutdown() {
  draining_.store(true);
  std::vector<StreamReactor*> streams;
  {
    absl::MutexLock lock(&streams_mu_);
    streams.assign(streams_.begin(), streams_.end());
    // Drain under the registry lock so that no stream is deleted meanwhile
    // (deletion unregisters first).
    for (StreamReactor* s : streams) s->Drain();
  }
}

void DiscernService::Stop() {
  if (!stop_watchdog_.HasBeenNotified()) stop_watchdog_.Notify();
  if (watchdog_.joinable()) watchdog_.join();
  pool_.Stop();
}

int DiscernService::OpenStreams() const {
  absl::MutexLock lock(&streams_mu_);
  return static_cast<int>(streams_.size());
}

void DiscernService::Unregister(StreamReactor* stream) {
  absl::MutexLock lock(&streams_mu_);
  if (streams_.erase(stream) == 0) return;
  auto it = streams_per_peer_.find(stream->peer_address());
  if (it != streams_per_peer_.end() && --it->second <= 0)
    streams_per_peer_.erase(it);
}

grpc::Status DiscernService::Admit(grpc::CallbackServerContext* context) const {
  if (!options_.tokens.empty()) {
    const auto& metadata = context->client_metadata();
    auto it = metadata.find("authorization");
    if (it == metadata.end()) {
      return grpc::Status(grpc::StatusCode::UNAUTHENTICATED,
                          "authorization: missing; send metadata "
                          "\"authorization: Bearer <token>\"");
    }
    const std::string value(it->second.data(), it->second.size());
    if (!absl::StartsWith(value, "Bearer ")) {
      return grpc::Status(grpc::StatusCode::UNAUTHENTICATED,
                          "authorization: must be \"Bearer <token>\"");
    }
    const std::string token = value.substr(7);
    bool known = false;
    for (const std::string& t : options_.tokens) {
      // Compare every byte so the time does not depend on where the first
      // difference is.
      if (t.size() == token.size()) {
        unsigned char diff = 0;
        for (size_t i = 0; i < t.size(); ++i)
          diff |= static_cast<unsigned char>(t[i] ^ token[i]);
        known = known || diff == 0;
      }
    }
    if (!known)
      return grpc::Status(grpc::StatusCode::PERMISSION_DENIED,
                          "authorization: token not accepted");
  }
  if (draining_.load())
    return grpc::Status(grpc::StatusCode::UNAVAILABLE,
                        "server is shutting down");
  if (pipeline_.load() == nullptr) {
    return grpc::Status(grpc::StatusCode::UNAVAILABLE,
                        "server is starting (model store not open yet)");
  }
  return grpc::Status::OK;
}

template <typename Request, typename Response, typename Work>
grpc::ServerUnaryReactor* DiscernService::RunUnary(
    const char* method, grpc::CallbackServerContext* context,
    const grpc::ByteBuffer* request_bytes, grpc::ByteBuffer* response_bytes,
    bool heavy, Work work) {
  auto* reactor = new UnaryReactor(DeadlineOf(context));
  const absl::Time start = absl::Now();
  grpc::Status admit = Admit(context);
  if (admit.ok() && heavy &&
      inflight_.fetch_add(1) >= options_.max_concurrent_analyses) {
    inflight_.fetch_sub(1);
    metrics_->CountRejected();
    admit = grpc::Status(
        grpc::StatusCode::RESOURCE_EXHAUSTED,
        absl::StrCat(
            "server busy: ", options_.max_concurrent_analyses,
            " calls in progress (max_concurrent_analyses); retry later"));
  }
  if (!admit.ok()) {
    metrics_->CountRequest(method, admit.error_code());
    reactor->Finish(admit);
    return reactor;
  }
  std::shared_ptr<CancelToken> token = reactor->token();
  auto run = [this, method, reactor, token, start, heavy, request_bytes,
              response_bytes, peer = context->peer(),
              work = std::move(work)]() mutable {
    const pipeline::Pipeline& p = *pipeline_.load();
    Request request;
    Response response;
    absl::Status status = ParseRequest(*request_bytes, method, peer, &request);
    if (status.ok()) {
      // The call's deadline and cancellation reach every stage the method
      // runs (the analysis of a frame, the SIFT of each training image).
      const ScopedCancel scope(token.get());
      status = work(request, &response, p, *token);
    }
    if (status.ok()) status = SerializeResponse(response, response_bytes);
    if (heavy) inflight_.fetch_sub(1);
    metrics_->CountRequest(method, static_cast<int>(status.code()));
    metrics_->ObserveLatency(method, MsSince(start));
    reactor->Finish(ToGrpcStatus(status));
  };
  if (!heavy) {
    run();
    return reactor;
  }
  metrics_->AddInflight(1);
  auto counted = [this, run = std::move(run)]() mutable {
    run();
    metrics_->AddInflight(-1);
  };
  if (!pool_.Submit(std::move(counted))) {
    inflight_.fetch_sub(1);
    metrics_->AddInflight(-1);
    reactor->Finish(
        grpc::Status(grpc::StatusCode::UNAVAILABLE, "server is shutting down"));
  }
  return reactor;
}

grpc::ServerUnaryReactor* DiscernService::Analyze(
    grpc::CallbackServerContext* context, const grpc::ByteBuffer* request_bytes,
    grpc::ByteBuffer* response_bytes) {
  return RunUnary<v1::AnalyzeRequest, v1::AnalyzeResponse>(
      "Analyze", context, request_bytes, response_bytes, true,
      [this](const v1::AnalyzeRequest& request, v1::AnalyzeResponse* response,
             const pipeline::Pipeline& p,
             const CancelToken& token) -> absl::Status {
        DISCERN_ASSIGN_OR_RETURN(pipeline::PipelineOptions options,
                                 OptionsFromProto(request.options()));
        DISCERN_RETURN_IF_ERROR(AnalyzeFrame(p, request.frame(), options, token,
                                             metrics_,
                                             response->mutable_result()));
        FitResultToSize(options_.max_send_message_bytes,
                        response->mutable_result());
        return absl::OkStatus();
      });
}

grpc::ServerBidiReactor<grpc::ByteBuffer, grpc::ByteBuffer>*
DiscernService::StreamAnalyze(grpc::CallbackServerContext* context) {
  grpc::Status admit = Admit(context);
  absl::MutexLock lock(&streams_mu_);
  const std::string peer = PeerAddress(context->peer());
  if (admit.ok() && static_cast<int>(streams_.size()) >= options_.max_streams) {
    metrics_->CountRejected();
    admit = grpc::Status(grpc::StatusCode::RESOURCE_EXHAUSTED,
                         absl::StrCat("server busy: ", options_.max_streams,
                                      " streams open (max_streams)"));
  }
  if (admit.ok() && options_.max_streams_per_peer > 0) {
    auto it = streams_per_peer_.find(peer);
    if (it != streams_per_peer_.end() &&
        it->second >= options_.max_streams_per_peer) {
      metrics_->CountRejected();
      admit = grpc::Status(
          grpc::StatusCode::RESOURCE_EXHAUSTED,
          absl::StrCat("server busy: ", it->second, " streams open from ",
                       peer.substr(0, 64), " (max_streams_per_peer)"));
    }
  }
  if (!admit.ok()) {
    metrics_->CountRequest("StreamAnalyze", admit.error_code());
    return new RejectedStream(admit);
  }
  auto* stream = new StreamReactor(this, context);
  streams_.insert(stream);
  ++streams_per_peer_[peer];
  return stream;
}

grpc::ServerUnaryReactor* DiscernService::RegisterObject(
    grpc::CallbackServerContext* context, const grpc::ByteBuffer* request_bytes,
    grpc::ByteBuffer* response_bytes) {
  return RunUnary<v1::RegisterObjectRequest, v1::RegisterObjectResponse>(
      "RegisterObject", context, request_bytes, response_bytes, true,
      [](const v1::RegisterObjectRequest& request,
         v1::RegisterObjectResponse* response, const pipeline::Pipeline& p,
         const CancelToken&) -> absl::Status {
        const bool from_structure = request.has_from_structure();
        if (from_structure == (request.images_size() > 0)) {
          return absl::InvalidArgumentError(
              "images / from_structure: set exactly one of the two");
        }
        recognition::ObjectModel model;
        if (from_structure) {
          const v1::FrameStructure& fs = request.from_structure();
          DISCERN_ASSIGN_OR_RETURN(pipeline::PipelineOptions options,
                                   OptionsFromProto(fs.options()));
          DISCERN_ASSIGN_OR_RETURN(
              RgbdFrame frame,
              DecodeFrame(fs.frame(), options, "from_structure.frame"));
          DISCERN_ASSIGN_OR_RETURN(
              model,
              p.RegisterStructure(request.label(), frame, options,
                                  static_cast<int>(fs.structure_rank())));
        } else {
          std::vector<recognition::TrainingImage> images;
          for (int i = 0; i < request.images_size(); ++i) {
            DISCERN_ASSIGN_OR_RETURN(
                recognition::TrainingImage image,
                TrainingImageFromProto(request.images(i),
                                       absl::StrCat("images[", i, "]")));
            images.push_back(std::move(image));
          }
          DISCERN_ASSIGN_OR_RETURN(model,
                                   p.RegisterObject(request.label(), images));
        }
        // The store's own creation time, as GetObject and ListObjects
        // report it.
        DISCERN_ASSIGN_OR_RETURN(const int64_t created,
                                 CreatedUnixMs(p, model.id));
        ObjectModelToProto(model, created, true, response->mutable_model());
        Log(LogLevel::kInfo, "model_registered",
            {{"model_id", model.id}, {"label", model.label}});
        return absl::OkStatus();
      });
}

grpc::ServerUnaryReactor* DiscernService::ListObjects(
    grpc::CallbackServerContext* context, const grpc::ByteBuffer* request_bytes,
    grpc::ByteBuffer* response_bytes) {
  return RunUnary<v1::ListObjectsRequest, v1::ListObjectsResponse>(
      "ListObjects", context, request_bytes, response_bytes, true,
      [](const v1::ListObjectsRequest& request,
         v1::ListObjectsResponse* response, const pipeline::Pipeline& p,
         const CancelToken&) -> absl::Status {
        DISCERN_ASSIGN_OR_RETURN(std::vector<store::ModelSummary> models,
                                 p.ListObjects());
        for (const store::ModelSummary& m : models) {
          if (request.label().empty() || m.label == request.label()) {
            ModelSummaryToProto(m, response->add_models());
          }
        }
        return absl::OkStatus();
      });
}

grpc::ServerUnaryReactor* DiscernService::GetObject(
    grpc::CallbackServerContext* context, const grpc::ByteBuffer* request_bytes,
    grpc::ByteBuffer* response_bytes) {
  return RunUnary<v1::GetObjectRequest, v1::GetObjectResponse>(
      "GetObject", context, request_bytes, response_bytes, true,
      [](const v1::GetObjectRequest& request, v1::GetObjectResponse* response,
         const pipeline::Pipeline& p, const CancelToken&) -> absl::Status {
        DISCERN_ASSIGN_OR_RETURN(recognition::ObjectModel model,
                                 p.GetObject(request.model_id()));
        DISCERN_ASSIGN_OR_RETURN(const int64_t created,
                                 CreatedUnixMs(p, model.id));
        ObjectModelToProto(model, created, true, response->mutable_model());
        return absl::OkStatus();
      });
}

grpc::ServerUnaryReactor* DiscernService::DeleteObject(
    grpc::CallbackServerContext* context, const grpc::ByteBuffer* request_bytes,
    grpc::ByteBuffer* response_bytes) {
  return RunUnary<v1::DeleteObjectRequest, v1::DeleteObjectResponse>(
      "DeleteObject", context, request_bytes, response_bytes, true,
      [](const v1::DeleteObjectRequest& request, v1::DeleteObjectResponse*,
         const pipeline::Pipeline& p, const CancelToken&) -> absl::Status {
        DISCERN_RETURN_IF_ERROR(p.DeleteObject(request.model_id()));
        Log(LogLevel::kInfo, "model_deleted",
            {{"model_id", request.model_id()}});
        return absl::OkStatus();
      });
}

grpc::ServerUnaryReactor* DiscernService::GetServerInfo(
    grpc::CallbackServerContext* context, const grpc::ByteBuffer* request_bytes,
    grpc::ByteBuffer* response_bytes) {
  return RunUnary<v1::GetServerInfoRequest, v1::GetServerInfoResponse>(
      "GetServerInfo", context, request_bytes, response_bytes, false,
      [this](const v1::GetServerInfoRequest&,
             v1::GetServerInfoResponse* response, const pipeline::Pipeline& p,
             const CancelToken&) -> absl::Status {
        response->set_version(options_.version);
        for (pipeline::PipelineKind kind : pipeline::Pipeline::Available()) {
          response->add_pipelines(PipelineToProto(kind));
          v1::PipelineInputs* inputs = response->add_pipeline_inputs();
          inputs->set_pipeline(PipelineToProto(kind));
          for (const std::string& need : pipeline::PipelineNeeds(kind))
            inputs->add_needs(need);
        }
        OptionsToProto(pipeline::PipelineOptions{},
                       response->mutable_default_options());
        response->mutable_default_options()->clear_recognition();
        for (const pipeline::ParameterInfo& info :
             pipeline::Pipeline::Parameters()) {
          v1::ParameterInfo* out = response->add_parameters();
          out->set_name(info.name);
          out->set_default_value(info.default_value);
          out->set_description(info.description);
        }
        v1::ServerLimits* limits = response->mutable_limits();
        limits->set_max_receive_message_bytes(
            options_.max_receive_message_bytes);
        limits->set_max_send_message_bytes(options_.max_send_message_bytes);
        limits->set_max_concurrent_analyses(options_.max_concurrent_analyses);
        limits->set_max_queued_frames_per_stream(options_.max_queued_frames);
        limits->set_default_queued_frames_per_stream(
            options_.default_queued_frames);
        limits->set_max_streams(options_.max_streams);
        limits->set_max_streams_per_peer(
            static_cast<uint32_t>(options_.max_streams_per_peer));
        limits->set_stream_first_message_timeout_s(
            options_.stream_first_message_timeout_s);
        limits->set_stream_idle_timeout_s(options_.stream_idle_timeout_s);
        limits->set_max_connection_age_s(options_.max_connection_age_s);
        limits->set_max_connection_age_grace_s(
            options_.max_connection_age_grace_s);
        limits->set_stream_window_bytes(options_.stream_window_bytes);
        response->set_model_count(p.ModelCount());
        response->set_model_store_backend(options_.model_store_backend);
        response->set_model_store_revision(p.AppliedRevision());
        response->set_tls(options_.tls);
        response->set_token_auth(!options_.tokens.empty());
        return absl::OkStatus();
      });
}

}  // namespace discern::server
