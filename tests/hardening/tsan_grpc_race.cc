// The canary of the TSan step (scripts/sanitize.sh tsan, docs/hardening.md): a
// deliberate data race through a gRPC callback path, which the TSan setup of
// the server tests (tests/hardening/tsan_grpc.cc, tsan_absl_mutex.cc,
// tsan.supp, ignore_noninstrumented_modules) must still report. Built and run
// only by the TSan step, against the same shims, options and suppressions;
// the step fails unless TSan reports this race with RacyReactor::OnReadDone on
// one side.
//
// A callback server (a generic bidi reactor, as discern's StreamReactor) and a
// callback client in one process: the client's thread starts a unary call and
// then writes `g_unguarded`; the server's reactor writes it in OnReadDone, on
// a gRPC thread, when the request arrives. Nothing orders the two writes (the
// request was already on its way when the client wrote), so it is a real race
// and TSan must flag it. Exit 0 if the call completed (TSan's own exit code 66
// and its report come first when it sees the race).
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

#include "grpcpp/generic/async_generic_service.h"
#include "grpcpp/generic/generic_stub.h"
#include "grpcpp/grpcpp.h"

namespace {

int g_unguarded = 0;  // written by both sides with no synchronisation

class RacyReactor : public grpc::ServerGenericBidiReactor {
 public:
  RacyReactor() { StartRead(&request_); }
  void OnReadDone(bool ok) override {
    if (!ok) {
      Finish(grpc::Status::OK);
      return;
    }
    g_unguarded = 2;  // the server side of the race
    response_ = request_;
    StartWriteAndFinish(&response_, grpc::WriteOptions(), grpc::Status::OK);
  }
  void OnDone() override { delete this; }

 private:
  grpc::ByteBuffer request_;
  grpc::ByteBuffer response_;
};

std::promise<void> g_started;    // CancelledReactor is running
std::promise<void> g_cancelled;  // its OnCancel has run

class CancelledReactor : public grpc::ServerGenericBidiReactor {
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
  grpc::ByteBuffer request_;
};

class RacyService : public grpc::CallbackGenericService {
 public:
  explicit RacyService(bool cancel) : cancel_(cancel) {}

 private:
  grpc::ServerGenericBidiReactor* CreateReactor(
      grpc::GenericCallbackServerContext*) override {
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
  builder.RegisterCallbackGenericService(&service);
  std::unique_ptr<grpc::Server> server = builder.BuildAndStart();
  if (server == nullptr || port == 0) {
    std::fprintf(stderr, "tsan_grpc_race: server did not start\n");
    return 1;
  }
  grpc::GenericStub stub(grpc::CreateChannel(
      "127.0.0.1:" + std::to_string(port), grpc::InsecureChannelCredentials()));
  grpc::ClientContext context;
  const std::string payload = "ping";
  grpc::Slice slice(payload);
  const grpc::ByteBuffer request(&slice, 1);
  grpc::ByteBuffer response;
  std::promise<grpc::Status> done;
  stub.UnaryCall(&context, "/discern.tsan.Race/Echo", grpc::StubOptions(),
                 &request, &response,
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
