// File: server/discern_service.h
//
// The discern.v1.Discern service on gRPC's callback API. Handlers only convert,
// hand the heavy work (decoding, the pipeline, model building) to a WorkerPool,
// convert back and map the status: no algorithm code here.
//
// StreamAnalyze: each stream has a bounded queue of received frames and
// analyses them one after the other, so results leave in frame order. LOSSLESS
// streams stop reading when the queue is full (HTTP/2 flow control then holds
// the sender back); REAL_TIME streams keep only the newest waiting frame and
// report each replaced frame in the next result (the exact count, and the ids
// of the last kMaxReportedDroppedFrameIds). An invalid frame gives a
// result with `error` set and the stream goes on. Writes are bounded too: a
// stream whose client does not read its results stops being analysed until it
// does.
//
// Every method takes its request as bytes (gRPC's raw callback methods) and
// parses it itself: a request that is not a valid message (truncated, invalid
// UTF-8 in a string, nested too deep, random bytes) gets INVALID_ARGUMENT
// "cannot parse request ..." and one rate-limited "unparsable_request" log
// line, instead of the UNIMPLEMENTED with an empty message that gRPC's typed
// callback handlers answer. In a stream such a message gets an error result
// (empty frame_id) and the stream goes on.
//
// Admission: at most max_concurrent_analyses unary analyses, max_streams
// streams and max_streams_per_peer streams from one address at once; beyond
// that calls get RESOURCE_EXHAUSTED. A watchdog thread ends streams that send
// no first message within stream_first_message_timeout_s, or that wait longer
// than stream_idle_timeout_s for the client with nothing in progress
// (DEADLINE_EXCEEDED), so that silent connections cannot hold every slot.
// Deadlines and cancellation reach the pipeline through a CancelToken.
//
//   DiscernService service(options, &metrics);
//   service.SetPipeline(pipeline.get());     // until then every call answers
//   UNAVAILABLE builder.RegisterService(&service);
//   ...
//   service.BeginShutdown();                 // new calls UNAVAILABLE, streams
//   stop reading and drain

#ifndef DISCERN_SERVER_DISCERN_SERVICE_H_
#define DISCERN_SERVER_DISCERN_SERVICE_H_

#include <atomic>
#include <map>
#include <memory>
#include <set>
#include <string>
#include <thread>
#include <vector>

#include "absl/base/thread_annotations.h"
#include "absl/synchronization/mutex.h"
#include "absl/synchronization/notification.h"
#include "core/pipeline/pipeline.h"
#include "discern/v1/discern_service.grpc.pb.h"
#include "server/metrics.h"
#include "server/worker_pool.h"

namespace discern::server {

// REAL_TIME streams: a result names at most this many dropped frames (the
// newest ones); its dropped_frames_before stays exact. With frame ids capped at
// wire::kMaxFrameIdBytes a stream holds at most 64 x 256 bytes of them.
inline constexpr size_t kMaxReportedDroppedFrameIds = 64;

struct ServiceOptions {
  int worker_threads = 2;  // pool threads doing the heavy work. >= 1
  int max_concurrent_analyses =
      32;  // unary Analyze / RegisterObject calls admitted at once. >= 1
  int max_streams = 64;  // StreamAnalyze calls open at once. >= 1
  // StreamAnalyze calls open at once from one peer address (its IP, without
  // the port); 0 = no limit. >= 0
  int max_streams_per_peer = 16;
  // A stream without a first message this long after it opened, or waiting
  // this long for the client's next message with nothing queued, analysed or
  // being written, ends with DEADLINE_EXCEEDED; 0 = never. >= 0
  double stream_first_message_timeout_s = 10.0;
  double stream_idle_timeout_s = 60.0;
  int default_queued_frames =
      4;  // per-stream queue when the client asks for 0. >= 1
  int max_queued_frames = 64;  // per-stream queue cap. >= default_queued_frames
  // Bearer tokens accepted in "authorization: Bearer <token>"; empty = no token
  // authentication.
  std::vector<std::string> tokens;
  // Reported by GetServerInfo only (the limits themselves are set on the gRPC
  // server builder).
  std::string version = "0.1.0";
  uint64_t max_receive_message_bytes = 16u << 20;
  uint64_t max_send_message_bytes = 16u << 20;
  bool tls = false;
  double max_connection_age_s = 0.0;         // 0 = connections are not aged
  double max_connection_age_grace_s = -1.0;  // -1 = no limit
  uint64_t stream_window_bytes = 0;          // 0 = gRPC's automatic window
  std::string model_store_backend;           // "sqlite" or "postgresql"
};

// OK, or kInvalidArgument naming the field.
absl::Status Validate(const ServiceOptions& options);

class StreamReactor;

// The generated service with every method in its raw form (requests and
// responses as grpc::ByteBuffer).
using RawDiscernService = v1::Discern::WithRawCallbackMethod_Analyze<
    v1::Discern::WithRawCallbackMethod_StreamAnalyze<
        v1::Discern::WithRawCallbackMethod_RegisterObject<
            v1::Discern::WithRawCallbackMethod_ListObjects<
                v1::Discern::WithRawCallbackMethod_GetObject<
                    v1::Discern::WithRawCallbackMethod_DeleteObject<
                        v1::Discern::WithRawCallbackMethod_GetServerInfo<
                            v1::Discern::Service>>>>>>>;

class DiscernService final : public RawDiscernService {
 public:
  DiscernService(const ServiceOptions& options, Metrics* metrics);
  ~DiscernService() override;

  // The pipeline that serves the calls (must outlive the service, or until
  // BeginShutdown + Stop).
  void SetPipeline(const pipeline::Pipeline* pipeline);

  // New calls get UNAVAILABLE; open streams stop reading, finish the frames
  // they hold and end (OK when the client had half-closed, else UNAVAILABLE
  // "server shutting down").
  void BeginShutdown();
  // Joins the workers and the watchdog (after the gRPC server's Shutdown has
  // returned).
  void Stop();

  int OpenStreams() const;

  // Each method: `request` holds a discern.v1 <Method>Request's bytes, and
  // `response` gets the <Method>Response's.
  grpc::ServerUnaryReactor* Analyze(grpc::CallbackServerContext* context,
                                    const grpc::ByteBuffer* request,
                                    grpc::ByteBuffer* response) override;
  grpc::ServerBidiReactor<grpc::ByteBuffer, grpc::ByteBuffer>* StreamAnalyze(
      grpc::CallbackServerContext* context) override;
  grpc::ServerUnaryReactor* RegisterObject(grpc::CallbackServerContext* context,
                                           const grpc::ByteBuffer* request,
                                           grpc::ByteBuffer* response) override;
  grpc::ServerUnaryReactor* ListObjects(grpc::CallbackServerContext* context,
                                        const grpc::ByteBuffer* request,
                                        grpc::ByteBuffer* response) override;
  grpc::ServerUnaryReactor* GetObject(grpc::CallbackServerContext* context,
                                      const grpc::ByteBuffer* request,
                                      grpc::ByteBuffer* response) override;
  grpc::ServerUnaryReactor* DeleteObject(grpc::CallbackServerContext* context,
                                         const grpc::ByteBuffer* request,
                                         grpc::ByteBuffer* response) override;
  grpc::ServerUnaryReactor* GetServerInfo(grpc::CallbackServerContext* context,
                                          const grpc::ByteBuffer* request,
                                          grpc::ByteBuffer* response) override;

 private:
  friend class StreamReactor;

  // OK, UNAUTHENTICATED (no bearer token) or PERMISSION_DENIED (an unknown
  // one); then UNAVAILABLE while starting or shutting down.
  grpc::Status Admit(grpc::CallbackServerContext* context) const;
  // Parses the request (INVALID_ARGUMENT "cannot parse request" when it is
  // not a `Request`), runs `work(request, &response, pipeline, token)` on the
  // pool with admission control (inline when not `heavy`), serializes the
  // response and finishes the returned reactor with the status.
  template <typename Request, typename Response, typename Work>
  grpc::ServerUnaryReactor* RunUnary(const char* method,
                                     grpc::CallbackServerContext* context,
                                     const grpc::ByteBuffer* request,
                                     grpc::ByteBuffer* response, bool heavy,
                                     Work work);
  void Unregister(StreamReactor* stream);
  // The watchdog: every so often, CheckTimeouts on every open stream.
  void WatchStreams();

  const ServiceOptions options_;
  Metrics* const metrics_;
  WorkerPool pool_;
  std::atomic<const pipeline::Pipeline*> pipeline_{nullptr};
  std::atomic<bool> draining_{false};
  std::atomic<int> inflight_{0};
  mutable absl::Mutex streams_mu_;
  std::set<StreamReactor*> streams_ ABSL_GUARDED_BY(streams_mu_);
  // Open streams per peer address (PeerAddress: the IP without the port).
  std::map<std::string, int> streams_per_peer_ ABSL_GUARDED_BY(streams_mu_);
  absl::Notification stop_watchdog_;
  std::thread watchdog_;
};

}  // namespace discern::server

#endif  // DISCERN_SERVER_DISCERN_SERVICE_H_
