// The canary of the TSan step (scripts/sanitize.sh tsan, docs/hardening.md): a
// deliberate data race through a gRPC callback path, which the TSan setup of
// the server tests (tests/hardening/tsan_grpc.cc, tsan_absl_mutex.cc,
// tsan.supp, ignore_noninstrumented_modules) must still report. Built as a
// CMake target (in a TSan build with the same shims as every test binary) and
// run only by the TSan step, with the same options and suppressions; the step
// fails unless TSan reports this race with RacyReactor::OnReadDone on one side.
//
// A callback server and a client in one process. The server implements
// discern's own generated service (StreamAnalyze, a bidi reactor like
// discern's StreamReactor), so its method handler is instrumented code, as in
// discern-server. The client is a generic stub's callback unary call to that
// method (one message and the half-close: the same bytes on the wire). After
// starting it, the main thread writes `g_unguarded`; the server's reactor
// writes it in OnReadDone, on a gRPC thread, when the request arrives. Nothing
// orders the two writes (the request was already on its way when the client
// wrote), so it is a real race and TSan must flag it. Exit 0 if the call
// completed (TSan's own exit code 66 and its report come first when it sees
// the race).
//
// Both halves matter (measured over 300 runs each of earlier versions):
//  - a generic service (grpc::CallbackGenericService) runs its method handler
//    inside libgrpc++, uninstrumented, so TSan cannot see the handler count
//    the reactor's set-up down before OnCancel (tsan_grpc.cc, edge 4) and
//    reports the reactor's construction against OnCancel's virtual call in
//    the shim instead of the deliberate race: 6 of 300 cancel runs (and one
//    CI run), whenever the handler and the cancellation run on different
//    threads;
//  - a ClientBidiReactor client ends StartCall with an acq_rel count-down that
//    a client reaction may already have done on the thread that had just run
//    the server's OnReadDone: a real happens-before, so TSan rightly stays
//    silent (11 of 300 read runs). After the callback unary call starts, the
//    main thread neither polls gRPC nor runs gRPC's instrumented header code.
//
// `tsan_grpc_race cancel`: the same through OnCancel, which the shim runs
// inline (tsan_grpc.cc, edge 4). The reactor tells the client it has started
// (a promise: an edge the client may rely on), the client cancels the call and
// then writes `g_unguarded`; the reactor writes it in OnCancel, on the gRPC
// thread that saw the cancellation. The cancellation travels through
// uninstrumented gRPC, so nothing orders the two writes and TSan must report
// the race with CancelledReactor::OnCancel on one side.

#include <cstdio>
#include <future>
#include <memory>
#include <string>

#include "discern/v1/discern_service.grpc.pb.h"
#include "grpcpp/generic/generic_stub.h"
#include "grpcpp/grpcpp.h"

namespace {

namespace v1 = discern::v1;
using Reactor = grpc::ServerBidiReactor<v1::StreamAnalyzeRequest,
                                        v1::StreamAnalyzeResponse>;

int g_unguarded = 0;  // written by both sides with no synchronisation

class RacyReactor : public Reactor {
 public:
  RacyReactor() { StartRead(&request_); }
  void OnReadDone(bool ok) override {
    if (!ok) {
      Finish(grpc::Status::OK);
      return;
    }
    g_unguarded = 2;  // the server side of the race
    response_.mutable_result()->set_frame_id(request_.frame().frame_id());
    StartWriteAndFinish(&response_, grpc::WriteOptions(), grpc::Status::OK);
  }
  void OnDone() override { delete this; }

 private:
  v1::StreamAnalyzeRequest request_;
  v1::StreamAnalyzeResponse response_;
};

std::promise<void> g_started;    // CancelledReactor is running
std::promise<void> g_cancelled;  // its OnCancel has run

class CancelledReactor : public Reactor {
 public:
  CancelledReactor() {
    StartRead(&request_);
    g_started.set_value();
  }
  void OnReadDone(bool) override {}  // waits for the cancellation
  void OnCancel() override {
    g_unguarded = 2;  // the server side of the race
    g_cancelled.set_value();
    Finish(grpc::Status::CANCELLED);
  }
  void OnDone() override { delete this; }

 private:
  v1::StreamAnalyzeRequest request_;
};

class RacyService : public v1::Discern::CallbackService {
 public:
  explicit RacyService(bool cancel) : cancel_(cancel) {}

 private:
  Reactor* StreamAnalyze(grpc::CallbackServerContext*) override {
    if (cancel_) return new CancelledReactor;
    return new RacyReactor;
  }
  const bool cancel_;
};

}  // namespace

int main(int argc, char** argv) {
  const bool cancel = argc > 1 && std::string(argv[1]) == "cancel";
  RacyService service(cancel);
  int port = 0;
  grpc::ServerBuilder builder;
  builder.AddListeningPort("127.0.0.1:0", grpc::InsecureServerCredentials(),
                           &port);
  builder.RegisterService(&service);
  std::unique_ptr<grpc::Server> server = builder.BuildAndStart();
  if (server == nullptr || port == 0) {
    std::fprintf(stderr, "tsan_grpc_race: server did not start\n");
    return 1;
  }
  grpc::GenericStub stub(grpc::CreateChannel(
      "127.0.0.1:" + std::to_string(port), grpc::InsecureChannelCredentials()));
  v1::StreamAnalyzeRequest message;
  message.mutable_frame()->set_frame_id("ping");
  const std::string payload = message.SerializeAsString();
  grpc::Slice slice(payload);
  const grpc::ByteBuffer request(&slice, 1);
  grpc::ByteBuffer response;
  grpc::ClientContext context;
  std::promise<grpc::Status> done;
  stub.UnaryCall(&context, "/discern.v1.Discern/StreamAnalyze",
                 grpc::StubOptions(), &request, &response,
                 [&done](grpc::Status s) { done.set_value(std::move(s)); });
  if (cancel) {
    g_started.get_future().wait();
    context.TryCancel();
  }
  g_unguarded = 1;  // the client side of the race
  if (cancel) g_cancelled.get_future().wait();
  const grpc::Status status = done.get_future().get();
  server->Shutdown();
  std::printf("tsan_grpc_race: call %s, g_unguarded = %d\n",
              status.ok() ? "ok" : status.error_message().c_str(), g_unguarded);
  if (cancel) return status.error_code() == grpc::StatusCode::CANCELLED ? 0 : 1;
  return status.ok() ? 0 : 1;
}
