// A client that streams synthetic frames to the server at argv[1] as fast as it
// can and prints one line per result, until it is killed. The bad-input
// catalogue SIGKILLs it mid-stream to check that a client that disappears
// without a goodbye leaves the server healthy.

#include <cstdio>
#include <iostream>
#include <thread>

#include "absl/strings/str_cat.h"
#include "grpcpp/create_channel.h"
#include "tests/server/server_test_util.h"

int main(int argc, char** argv) {
  if (argc != 2) {
    std::cerr << "usage: vanishing_client HOST:PORT\n";
    return 2;
  }
  const std::vector<discern::v1::Frame> frames =
      discern::server::testing::SyntheticFrames(2, 0.25, 7);
  if (frames.empty()) return 1;
  auto stub = discern::v1::Discern::NewStub(
      grpc::CreateChannel(argv[1], grpc::InsecureChannelCredentials()));
  grpc::ClientContext context;
  auto stream = stub->StreamAnalyze(&context);
  std::thread reader([&] {
    discern::v1::StreamAnalyzeResponse response;
    while (stream->Read(&response)) {
      std::printf("result %s\n", response.result().frame_id().c_str());
      std::fflush(stdout);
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
