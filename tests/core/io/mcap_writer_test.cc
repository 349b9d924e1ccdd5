// Tests for core/io/mcap_writer.h: what it writes is read back by @mcap/core
// (tests/node/read_mcap.js: the stream reader with every CRC checked, and the
// indexed reader through the summary) and by discern's own reader, byte for
// byte; a writer that never closes leaves a file that plays up to its last
// chunk.

#include "core/io/mcap_writer.h"

#include <filesystem>

#include "absl/strings/str_cat.h"
#include "core/io/recording.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "tests/testing/node_recordings.h"
#include "tests/testing/status_matchers.h"

namespace discern::io {
namespace {

using ::discern::testing::StatusIs;
using ::testing::HasSubstr;

namespace fs = std::filesystem;

class McapWriterTest : public ::testing::TestWithParam<std::string> {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() /
           absl::StrCat("discern_mcap_writer_", getpid());
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }
  fs::path dir_;
};

// Message i of channel c: a size that varies, bytes that name both.
std::string Payload(int c, int i) {
  std::string s = absl::StrCat("channel ", c, " message ", i, " ");
  s.resize(s.size() + (i * 37 + c * 101) % 900,
           static_cast<char>('a' + i % 26));
  return s;
}

TEST_P(McapWriterTest, McapCoreAndDiscernReadBackEveryMessage) {
  const std::string path = (dir_ / "out.mcap").string();
  ASSERT_OK_AND_ASSIGN(std::unique_ptr<McapWriter> w,
                       McapWriter::Create(path, {.profile = "ros2",
                                                 .compression = GetParam(),
                                                 .chunk_bytes = 4096}));
  ASSERT_OK_AND_ASSIGN(
      uint16_t image,
      w->AddSchema("sensor_msgs/msg/Image", "ros2msg", "uint32 height"));
  ASSERT_OK_AND_ASSIGN(
      uint16_t a,
      w->AddChannel("/a", "cdr", image, {{"offered_qos_profiles", ""}}));
  ASSERT_OK_AND_ASSIGN(uint16_t b, w->AddChannel("/b", "json", 0));
  const int64_t t0 = 1700000000000000000;
  for (int i = 0; i < 40; ++i) {
    ASSERT_OK(w->Write(a, t0 + i * 1000, t0 + i * 1000, Payload(a, i)));
    if (i % 2 == 0) {
      ASSERT_OK(w->Write(b, t0 + i * 1000 + 500, t0, Payload(b, i)));
    }
  }
  EXPECT_THAT(
      w->Write(7, t0, t0, "x"),
      StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("channel_id: 7")));
  ASSERT_OK(w->Close());
  EXPECT_EQ(w->message_count(), 60u);

  ASSERT_OK_AND_ASSIGN(std::unique_ptr<Recording> rec, OpenMcapFile(path));
  EXPECT_THAT(rec->warnings(), ::testing::IsEmpty());
  ASSERT_EQ(rec->messages().size(), 60u);
  int seen[2] = {0, 0};
  for (const RecordingMessage& m : rec->messages()) {
    const RecordingTopic& t = rec->topics()[m.topic];
    const int c = t.name == "/a" ? a : b;
    const int i = seen[c - 1]++ * (c == a ? 1 : 2);
    ASSERT_OK_AND_ASSIGN(std::string bytes, rec->Read(m));
    EXPECT_EQ(bytes, Payload(c, i));
    EXPECT_EQ(m.log_time_ns, t0 + i * 1000 + (c == b ? 500 : 0));
  }
  EXPECT_EQ(rec->topics()[0].type, "sensor_msgs/Image");

  const std::string node = ::discern::testing::FindNode();
  if (node.empty())
    GTEST_SKIP() << "node not found (scripts/install_deps.sh installs it)";
  nlohmann::json j;
  const std::string error =
      ::discern::testing::ReadMcapWithNode(node, path, &j);
  ASSERT_TRUE(error.empty()) << error;
  EXPECT_EQ(j["profile"], "ros2");
  EXPECT_EQ(j["library"], "discern");
  EXPECT_EQ(j["messageCount"], 60);
  EXPECT_GT(j["chunkCount"].get<int>(), 5);  // 4 KiB chunks
  EXPECT_EQ(j["statistics"]["messageCount"], 60);
  EXPECT_EQ(j["statistics"]["chunkCount"], j["chunkCount"]);
  ASSERT_EQ(j["channels"].size(), 2u);
  EXPECT_EQ(j["channels"][0]["topic"], "/a");
  EXPECT_EQ(j["channels"][0]["schema"], "sensor_msgs/msg/Image");
  EXPECT_EQ(j["channels"][0]["count"], 40);
  EXPECT_EQ(j["channels"][1]["count"], 20);
  EXPECT_EQ(j["channels"][0]["logTimesInOrder"], true);
}

TEST_P(McapWriterTest, AFileNeverClosedPlaysUpToItsLastChunk) {
  const std::string path = (dir_ / "open.mcap").string();
  {
    ASSERT_OK_AND_ASSIGN(std::unique_ptr<McapWriter> w,
                         McapWriter::Create(path, {.compression = GetParam(),
                                                   .chunk_bytes = 2048}));
    ASSERT_OK_AND_ASSIGN(uint16_t a, w->AddChannel("/a", "json", 0));
    for (int i = 0; i < 30; ++i) ASSERT_OK(w->Write(a, i, i, Payload(a, i)));
    // Destroyed without Close(): the open chunk and the summary are lost.
  }
  ASSERT_OK_AND_ASSIGN(std::unique_ptr<Recording> rec, OpenMcapFile(path));
  ASSERT_FALSE(rec->warnings().empty());
  EXPECT_THAT(rec->warnings()[0], HasSubstr("no footer at the end"));
  ASSERT_GT(rec->messages().size(), 10u);
  ASSERT_LT(rec->messages().size(), 30u);
  for (size_t i = 0; i < rec->messages().size(); ++i) {
    ASSERT_OK_AND_ASSIGN(std::string bytes, rec->Read(rec->messages()[i]));
    EXPECT_EQ(bytes, Payload(1, static_cast<int>(i)));
  }
}

INSTANTIATE_TEST_SUITE_P(Compressions, McapWriterTest,
                         ::testing::Values("", "zstd", "lz4"),
                         [](const auto& info) {
                           return info.param.empty() ? std::string("none")
                                                     : info.param;
                         });

TEST(McapWriterOptionsTest, InvalidOptionsNameTheField) {
  EXPECT_THAT(
      McapWriter::Create("/tmp/x.mcap", {.compression = "bz2"}).status(),
      StatusIs(absl::StatusCode::kInvalidArgument,
               HasSubstr("compression: \"bz2\"")));
  EXPECT_THAT(McapWriter::Create("/nonexistent/dir/x.mcap").status(),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       HasSubstr("/nonexistent/dir/x.mcap: cannot create")));
}

}  // namespace
}  // namespace discern::io
