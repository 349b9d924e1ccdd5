// A client that streams synthetic frames to the server at argv[1] as fast as it
// can and prints one line per result, until it is killed. The bad-input
// catalogue checks that a client that disappears mid-stream without a goodbye
// leaves the server healthy. With argv[2] = N the client SIGKILLs itself once
// it has printed N results (still writing at full speed), so the kill comes
// after the stream is known to be working however slow the build (TSan) or the
// machine; without it, the test kills it after a fixed time.

#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <iostream>
#include <thread>

#include "absl/strings/str_cat.h"
#include "grpcpp/create_channel.h"
#include "tests/server/server_test_util.h"

int main(int argc, char** argv) {
  if (argc != 2 && argc != 3) {
    std::cerr << "usage: vanishing_client HOST:PORT [KILL_AFTER_RESULTS]\n";
    return 2;
  }
  const long kill_after = argc == 3 ? std::atol(argv[2]) : 0;
  const std::vector<discern::v1::Frame> frames =
      discern::server::testing::SyntheticFrames(2, 0.25, 7);
  if (frames.empty()) return 1;
  auto stub = discern::v1::Discern::NewStub(
      grpc::CreateChannel(argv[1], grpc::InsecureChannelCredentials()));
  grpc::ClientContext context;
  auto stream = stub->StreamAnalyze(&context);
  std::thread reader([&] {
    discern::v1::StreamAnalyzeResponse response;
    long results = 0;
    while (stream->Read(&response)) {
      std::printf("result %s\n", response.result().frame_id().c_str());
      std::fflush(stdout);
      if (kill_after > 0 && ++results >= kill_after) std::raise(SIGKILL);
    }
  });
  for (long i = 0;; ++i) {
    discern::v1::StreamAnalyzeRequest request;
    *request.mutable_frame() = frames[i % frames.size()];
    request.mutable_frame()->set_frame_id(absl::StrCat("v", i));
    if (i == 0)
      *request.mutable_options() = discern::server::testing::TabletopOptions();
    if (!stream->Write(request)) break;
  }
  reader.join();
  return stream->Finish().ok() ? 0 : 1;
}
