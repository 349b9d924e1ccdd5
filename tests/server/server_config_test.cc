// LoadConfigFile: the YAML config file of discern-server. A config whose
// settings would be dropped or chosen by accident is refused by name, never
// half-applied.

#include "server/server_config.h"

#include <sys/stat.h>

#include <cstdio>
#include <fstream>
#include <string>
#include <thread>

#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "tests/server/server_test_util.h"

namespace discern::server {
namespace {

using ::testing::AllOf;
using ::testing::HasSubstr;

std::string Write(const std::string& name, const std::string& text) {
  const std::string path = testing::TempDir("config_" + name) + "/server.yaml";
  std::ofstream out(path, std::ios::binary);
  out << text;
  EXPECT_TRUE(out.good()) << path;
  return path;
}

TEST(LoadConfigFile, SetsEachKeyItNames) {
  ServerConfig c;
  const std::string path =
      Write("ok", "port: 7001\nmax_streams: 3\nlog_level: debug\n");
  ASSERT_TRUE(LoadConfigFile(path, &c).ok());
  EXPECT_EQ(c.port, 7001);
  EXPECT_EQ(c.max_streams, 3);
  EXPECT_EQ(c.log_level, "debug");
  EXPECT_EQ(c.worker_threads, ServerConfig().worker_threads);  // untouched
}

TEST(LoadConfigFile, EmptyFileKeepsTheDefaults) {
  for (const char* text : {"", "# no settings\n", "---\n", "---\n...\n"}) {
    ServerConfig c;
    EXPECT_TRUE(LoadConfigFile(Write("empty", text), &c).ok()) << text;
    EXPECT_EQ(c.port, ServerConfig().port);
  }
}

// An empty first document must not hide the settings of a second one.
TEST(LoadConfigFile, SettingsAfterAnEmptyFirstDocumentAreRefusedNotDropped) {
  for (const char* text : {"---\n---\nport: 7001\n", "~\n---\nport: 7001\n"}) {
    ServerConfig c;
    const absl::Status s = LoadConfigFile(Write("empty_first", text), &c);
    EXPECT_EQ(s.code(), absl::StatusCode::kInvalidArgument) << text;
    EXPECT_THAT(s.message(), HasSubstr("more than one document")) << text;
  }
}

// --config=/dev/stdin or a process substitution: a pipe has no size to ask.
TEST(LoadConfigFile, ReadsAPipe) {
  const std::string fifo = testing::TempDir("config_fifo") + "/server.yaml";
  ASSERT_EQ(mkfifo(fifo.c_str(), 0600), 0);
  std::thread writer([&fifo] {
    std::ofstream out(fifo);
    out << "port: 7003\n";
  });
  ServerConfig c;
  const absl::Status s = LoadConfigFile(fifo, &c);
  writer.join();
  ASSERT_TRUE(s.ok()) << s;
  EXPECT_EQ(c.port, 7003);
}

TEST(LoadConfigFile, MallocArenasIsAKeyAndValidateBoundsIt) {
  ServerConfig c;
  ASSERT_TRUE(LoadConfigFile(Write("arenas", "malloc_arenas: 0\n"), &c).ok());
  EXPECT_EQ(c.malloc_arenas, 0);
  EXPECT_EQ(ServerConfig().malloc_arenas, -1);  // one per core by default
  EXPECT_TRUE(Validate(c).ok());
  c.malloc_arenas = -2;
  EXPECT_THAT(Validate(c).message(), HasSubstr("malloc_arenas"));
  c.malloc_arenas = 1025;
  EXPECT_THAT(Validate(c).message(), HasSubstr("outside [-1, 1024]"));
}

TEST(LoadConfigFile, StreamWindowBytesIsAKeyAndValidateBoundsIt) {
  ServerConfig c;
  EXPECT_EQ(c.stream_window_bytes, 65535);  // fixed, not gRPC's BDP sizing
  ASSERT_TRUE(
      LoadConfigFile(Write("window", "stream_window_bytes: 0\n"), &c).ok());
  EXPECT_EQ(c.stream_window_bytes, 0);
  EXPECT_TRUE(Validate(c).ok());
  for (int64_t bad : {int64_t{-1}, int64_t{1000}, int64_t{1} << 31}) {
    c.stream_window_bytes = bad;
    const absl::Status s = Validate(c);
    EXPECT_EQ(s.code(), absl::StatusCode::kInvalidArgument) << bad;
    EXPECT_THAT(s.message(), AllOf(HasSubstr("stream_window_bytes"),
                                   HasSubstr("[65535, 2147483647]")))
        << bad;
  }
}

// A key less indented than an indented first key starts a second YAML
// document; YAML::LoadFile read only the first and dropped max_streams.
TEST(LoadConfigFile, KeyOutsideTheFirstMappingIsRefusedNotDropped) {
  ServerConfig c;
  const absl::Status s =
      LoadConfigFile(Write("two_docs", "  port: 7001\nmax_streams: 3\n"), &c);
  EXPECT_EQ(s.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(s.message(), AllOf(HasSubstr("server.yaml"),
                                 HasSubstr("more than one document")));
  const absl::Status dashes =
      LoadConfigFile(Write("dashes", "port: 7001\n---\nmax_streams: 3\n"), &c);
  EXPECT_THAT(dashes.message(), HasSubstr("more than one document"));
}

TEST(LoadConfigFile, RepeatedKeyIsRefusedByName) {
  ServerConfig c;
  const absl::Status s =
      LoadConfigFile(Write("repeat", "port: 7001\nport: 7002\n"), &c);
  EXPECT_EQ(s.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(s.message(), HasSubstr("\"port\" appears more than once"));
}

// After a stray ',' behind a document yaml-cpp 0.7's parser (Debian 12's)
// stops advancing
// and reports empty documents for ever (tests/fuzz/regressions/intrinsics/);
// YAML::Load reads the first document as a map, and the document walk must end
// with an error, not hang.
TEST(LoadConfigFile, StrayCommaAfterTheMappingFailsInsteadOfLooping) {
  ServerConfig c;
  for (const char* text : {"{port: 7001},\n", "port: 7001\n...\n,\n"}) {
    const absl::Status s = LoadConfigFile(Write("comma", text), &c);
    EXPECT_EQ(s.code(), absl::StatusCode::kInvalidArgument) << text;
    EXPECT_THAT(s.message(), HasSubstr("more than 64 documents")) << text;
  }
}

// A syntax error is refused with yaml-cpp's message and the line.
TEST(LoadConfigFile, SyntaxErrorNamesTheLine) {
  ServerConfig c;
  const absl::Status s = LoadConfigFile(Write("syntax", "port: 7001\n,\n"), &c);
  EXPECT_EQ(s.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(s.message(), HasSubstr("line 2"));
}

TEST(LoadConfigFile, FileOverOneMebibyteIsRefused) {
  ServerConfig c;
  const absl::Status s = LoadConfigFile(
      Write("big", "port: 7001\n" + std::string((1 << 20) + 1, '#')), &c);
  EXPECT_EQ(s.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(s.message(), HasSubstr("at most 1048576 are read"));
  EXPECT_EQ(c.port, ServerConfig().port);
}

TEST(LoadConfigFile, MissingFileAndUnknownKeyAreNamed) {
  ServerConfig c;
  EXPECT_EQ(LoadConfigFile("/nonexistent/discern.yaml", &c).code(),
            absl::StatusCode::kNotFound);
  EXPECT_THAT(LoadConfigFile(Write("unknown", "prot: 5\n"), &c).message(),
              HasSubstr("unknown key \"prot\""));
  EXPECT_THAT(LoadConfigFile(Write("type", "port: [1]\n"), &c).message(),
              HasSubstr("port: wrong type"));
  EXPECT_THAT(LoadConfigFile(testing::TempDir("config_dir"), &c).message(),
              HasSubstr("is a directory"));
}

}  // namespace
}  // namespace discern::server
