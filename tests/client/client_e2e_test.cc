// discern-client end to end: every subcommand as a child process against real
// discern-server processes on loopback (started here with --port 0), including
// the output contract, eval on the mOSD learn set (when DISCERN_DATA_DIR has
// it), round-robin over three replicas, token and TLS authentication.

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <map>
#include <set>

#include "client/rle.h"
#include "core/io/image_io.h"
#include "core/io/intrinsics_io.h"
#include "core/io/sequence.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "nlohmann/json.hpp"
#include "opencv2/imgcodecs.hpp"
#include "opencv2/imgproc.hpp"
#include "tests/client/subprocess.h"
#include "tests/testing/node_recordings.h"
#include "tests/testing/status_matchers.h"
#include "tests/testing/test_data.h"
#include "tests/testing/unorganized_scene.h"

namespace discern::client {
namespace {

namespace fs = std::filesystem;
using ::discern::client::testing::RunProcess;
using ::discern::client::testing::RunResult;
using ::discern::client::testing::ServerProcess;
using ::testing::HasSubstr;

const char kClient[] = DISCERN_CLIENT_BIN;
const char kServer[] = DISCERN_SERVER_BIN;

fs::path TempDir(const std::string& name) {
  const fs::path dir =
      fs::path(::testing::TempDir()) / ("discern_client_e2e_" + name);
  fs::remove_all(dir);
  fs::create_directories(dir);
  return dir;
}

std::string Describe(const RunResult& r) {
  return "exit " + std::to_string(r.exit_code) + "\nstdout:\n" + r.out +
         "\nstderr:\n" + r.err;
}

class ClientE2E : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    std::string error;
    server_ = ServerProcess::Start(kServer, {}, &error).release();
    if (server_ == nullptr) start_error_ = new std::string(error);
  }
  static void TearDownTestSuite() {
    delete server_;
    server_ = nullptr;
  }
  void SetUp() override { ASSERT_NE(server_, nullptr) << *start_error_; }

  // discern-client --server <the suite's server> <args...>
  static RunResult Client(std::vector<std::string> args,
                          const std::string& server = "") {
    std::vector<std::string> argv{kClient, "--server",
                                  server.empty() ? server_->address() : server};
    argv.insert(argv.end(), args.begin(), args.end());
    return RunProcess(argv);
  }

  static ServerProcess* server_;
  static std::string* start_error_;
};
ServerProcess* ClientE2E::server_ = nullptr;
std::string* ClientE2E::start_error_ = nullptr;

nlohmann::json ReadJson(const fs::path& path) {
  std::ifstream in(path);
  return nlohmann::json::parse(in);
}

TEST_F(ClientE2E, HealthExitsZeroWhenServing) {
  const RunResult r = Client({"health"});
  EXPECT_EQ(r.exit_code, 0) << Describe(r);
  EXPECT_THAT(r.out, HasSubstr("SERVING"));
}

TEST_F(ClientE2E, HealthFailsWhenNoServerListens) {
  const std::string nowhere =
      "127.0.0.1:" + std::to_string(testing::UnusedPort());
  const RunResult r =
      Client({"--attempts", "2", "--deadline-ms", "3000", "health"}, nowhere);
  EXPECT_EQ(r.exit_code, 1) << Describe(r);
  EXPECT_THAT(r.err, HasSubstr("UNAVAILABLE"));
}

TEST_F(ClientE2E, InfoPrintsVersionPipelinesAndParameters) {
  const RunResult r = Client({"info"});
  ASSERT_EQ(r.exit_code, 0) << Describe(r);
  EXPECT_THAT(r.out, HasSubstr("version "));
  EXPECT_THAT(r.out, HasSubstr("PIPELINE_STRUCTURE_DISCOVERY"));
  // The window behind LOSSLESS back-pressure (the server's default).
  EXPECT_THAT(r.out, HasSubstr("stream window 65535 bytes"));
  const RunResult j = Client({"info", "--json"});
  ASSERT_EQ(j.exit_code, 0) << Describe(j);
  EXPECT_FALSE(
      nlohmann::json::parse(j.out)["version"].get<std::string>().empty());
}

// The output contract: per frame <id>.json (masks as COCO RLE
// agreeing with their boxes) and a 16-bit <id>_labels.png whose values 1 + rank
// name structures of the JSON containing those pixels.
TEST_F(ClientE2E, StreamSyntheticWritesTheOutputContract) {
  const fs::path out = TempDir("contract");
  const RunResult r =
      Client({"--out", out.string(), "--labels", "--overlays", "--report",
              "stream", "synthetic:2", "--rate", "max", "--max-frames", "1"});
  ASSERT_EQ(r.exit_code, 0) << Describe(r);
  EXPECT_THAT(r.out, HasSubstr("frame 1/1 id=synth_000000"));
  EXPECT_THAT(r.out, HasSubstr("overlays: " + (out / "overlays").string()));
  EXPECT_THAT(r.out, HasSubstr("report: " + (out / "index.html").string()));
  EXPECT_FALSE(fs::exists(out / "synth_000001.json"));  // --max-frames 1
  for (const std::string id : {"synth_000000"}) {
    SCOPED_TRACE(id);
    const nlohmann::json j = ReadJson(out / (id + ".json"));
    EXPECT_EQ(j["frame_id"], id);
    for (const char* key :
         {"timestamp", "timings_ms", "structures", "planes", "objects"}) {
      EXPECT_TRUE(j.contains(key)) << key;
    }
    EXPECT_TRUE(j["timings_ms"].contains("total"));
    const cv::Mat labels =
        cv::imread((out / (id + "_labels.png")).string(), cv::IMREAD_UNCHANGED);
    ASSERT_EQ(labels.type(), CV_16UC1);
    ASSERT_EQ(labels.size(), cv::Size(640, 480));
    ASSERT_FALSE(j["structures"].empty());
    std::map<int, cv::Mat> masks;
    int previous_rank = -1;
    for (const nlohmann::json& s : j["structures"]) {
      const int rank = s["rank"];
      EXPECT_GT(rank, previous_rank);  // in rank order, each rank once
      previous_rank = rank;
      for (const char* key : {"score", "bbox", "mask", "centroid", "features"})
        EXPECT_TRUE(s.contains(key)) << key;
      ASSERT_OK_AND_ASSIGN(CocoRle rle, RleFromJson(s["mask"]));
      EXPECT_EQ(rle.height, 480);
      EXPECT_EQ(rle.width, 640);
      ASSERT_OK_AND_ASSIGN(cv::Mat mask, DecodeRle(rle));
      // bbox = the inclusive bounding box of the mask's pixels.
      std::vector<cv::Point> points;
      cv::findNonZero(mask, points);
      ASSERT_FALSE(points.empty()) << "rank " << rank;
      const cv::Rect box = cv::boundingRect(points);
      EXPECT_EQ(s["bbox"],
                nlohmann::json::array({box.x, box.y, box.x + box.width - 1,
                                       box.y + box.height - 1}));
      masks[rank] = mask;
      const double z = s["centroid"][2];
      EXPECT_TRUE(z == 0.0 || (z > 0.3 && z < 8.0))
          << z;  // metres in front of the camera
    }
    // Every labelled pixel belongs to the structure its value names.
    int labelled = 0, inside = 0;
    for (int y = 0; y < labels.rows; ++y) {
      for (int x = 0; x < labels.cols; ++x) {
        const int v = labels.at<uint16_t>(y, x);
        if (v == 0) continue;
        ++labelled;
        auto it = masks.find(v - 1);
        ASSERT_NE(it, masks.end())
            << "label " << v << " names no structure of the JSON";
        if (it->second.at<uint8_t>(y, x) != 0) ++inside;
      }
    }
    EXPECT_GT(labelled, 640 * 480 / 10);
    EXPECT_EQ(inside, labelled);
    EXPECT_TRUE(fs::exists(out / "overlays" / (id + ".png")));
  }
  std::ifstream html(out / "index.html");
  const std::string report((std::istreambuf_iterator<char>(html)),
                           std::istreambuf_iterator<char>());
  EXPECT_THAT(report, HasSubstr("overlays/synth_000000.png"));
  EXPECT_THAT(report, HasSubstr("round trip"));
}

TEST_F(ClientE2E, SynthThenStreamTheTumFolderAsRecordedAndLooping) {
  const fs::path tum = TempDir("tum");
  const RunResult w = Client({"synth", tum.string(), "--frames", "1"});
  ASSERT_EQ(w.exit_code, 0) << Describe(w);
  EXPECT_TRUE(fs::exists(tum / "rgb.txt"));
  const RunResult r = Client({"--pipeline", "tabletop", "stream", tum.string(),
                              "--loop", "--max-frames", "2"});
  ASSERT_EQ(r.exit_code, 0) << Describe(r);
  EXPECT_THAT(r.out, HasSubstr("tum sequence"));
  EXPECT_THAT(r.out, HasSubstr("frame 1/2 id=synth_000000 "));
  EXPECT_THAT(r.out, HasSubstr("frame 2/2 id=synth_000000_pass1 "));
  EXPECT_THAT(r.out, HasSubstr("2 frames sent, 2 results, 0 dropped"));
}

TEST_F(ClientE2E, RealtimeStreamReportsEveryDroppedFrame) {
  const RunResult r =
      Client({"--pipeline", "tabletop", "stream", "synthetic:6", "--rate",
              "max", "--mode", "realtime", "--queue", "1"});
  ASSERT_EQ(r.exit_code, 0) << Describe(r);
  // Every frame is either answered or reported dropped: results + dropped =
  // sent.
  int sent = 0, results = 0, dropped = 0;
  const size_t at = r.out.find("stream: ");
  ASSERT_NE(at, std::string::npos) << r.out;
  ASSERT_EQ(std::sscanf(r.out.c_str() + at,
                        "stream: %d frames sent, %d results, %d dropped", &sent,
                        &results, &dropped),
            3);
  EXPECT_EQ(sent, 6);
  EXPECT_EQ(results + dropped, 6);
}

TEST_F(ClientE2E, StreamsThePclGrabberLayout) {
  DISCERN_REQUIRE_DATA(grabber, "pcl/grabber_sequences");
  const RunResult r = Client(
      {"--pipeline", "tabletop", "stream", grabber.string(), "--rate", "max"});
  ASSERT_EQ(r.exit_code, 0) << Describe(r);
  EXPECT_THAT(r.out, HasSubstr("3 frames sent, 3 results"));
}

// Per-frame result JSON files of `dir` in name order, without what differs
// between runs or sources (the frame id, the timings).
std::vector<nlohmann::json> ResultsWithoutIds(const fs::path& dir) {
  std::vector<fs::path> files;
  for (const auto& e : fs::directory_iterator(dir)) {
    if (e.path().extension() == ".json") files.push_back(e.path());
  }
  std::sort(files.begin(), files.end());
  std::vector<nlohmann::json> out;
  for (const fs::path& f : files) {
    nlohmann::json j = ReadJson(f);
    j.erase("frame_id");
    j.erase("timings_ms");
    out.push_back(std::move(j));
  }
  return out;
}

// A ROS 2 recording written by other implementations (@mcap/core and
// @foxglove/rosmsg2-serialization) from the frames of a TUM folder streams to
// the same results as the folder itself (the .db3 storage gives the same
// frames: tests/core/io/recording_test.cc), and --mcap writes the results as
// Foxglove channels that @mcap/core reads back.
TEST_F(ClientE2E, StreamsRos2RecordingsLikeTheirFrames) {
  const std::string node = ::discern::testing::FindNode();
  if (node.empty())
    GTEST_SKIP() << "node not found (scripts/install_deps.sh installs it)";
  const fs::path dir = TempDir("ros2");
  ASSERT_EQ(
      Client({"synth", (dir / "tum").string(), "--frames", "2"}).exit_code, 0);
  ASSERT_OK_AND_ASSIGN(auto seq,
                       io::SequenceReader::Create((dir / "tum").string()));
  std::vector<RgbdFrame> frames;
  for (size_t i = 0; i < seq->size(); ++i) {
    ASSERT_OK_AND_ASSIGN(RgbdFrame f, seq->Read(i));
    frames.push_back(std::move(f));
  }
  const std::string error = ::discern::testing::WriteNodeRecordings(
      node, dir, frames, {{"run.mcap", "zstd_raw"}});
  ASSERT_TRUE(error.empty()) << error;
  std::vector<std::vector<nlohmann::json>> results;
  // The MCAP run also writes its results as MCAP (--mcap), checked below.
  const fs::path results_mcap = dir / "results.mcap";
  for (const char* source : {"tum", "run.mcap"}) {
    const fs::path out = dir / (std::string("out_") + source);
    std::vector<std::string> args = {"--pipeline", "tabletop", "--out",
                                     out.string()};
    if (std::string(source) == "run.mcap")
      args.insert(args.end(), {"--mcap", results_mcap.string()});
    args.insert(args.end(),
                {"stream", (dir / source).string(), "--rate", "max"});
    const RunResult r = Client(args);
    ASSERT_EQ(r.exit_code, 0) << Describe(r);
    EXPECT_THAT(r.out, HasSubstr("2 frames sent, 2 results"));
    if (std::string(source) != "tum") {
      EXPECT_THAT(r.out, HasSubstr("source: colour: /camera/color/image_raw "
                                   "(sensor_msgs/Image, 2 messages)"));
      EXPECT_THAT(
          r.out,
          HasSubstr("source: depth: /camera/aligned_depth_to_color/image_raw"));
      EXPECT_THAT(r.out, ::testing::Not(HasSubstr("warning:")));
    }
    if (std::string(source) == "run.mcap") {
      EXPECT_THAT(r.out,
                  HasSubstr("mcap: " + results_mcap.string() + " (2 frames"));
    }
    results.push_back(ResultsWithoutIds(out));
  }
  ASSERT_EQ(results[0].size(), 2u);
  EXPECT_FALSE(results[0][0]["structures"].empty());
  for (size_t source = 1; source < results.size(); ++source) {
    ASSERT_EQ(results[source].size(), results[0].size());
    for (size_t i = 0; i < results[0].size(); ++i) {
      EXPECT_TRUE(results[source][i] == results[0][i])
          << "source " << source << " frame " << i
          << " differs from the TUM folder's: "
          << nlohmann::json::diff(results[0][i], results[source][i])
                 .dump()
                 .substr(0, 2000);
    }
  }

  // --mcap: the results as Foxglove channels, read back by @mcap/core and
  // decoded with protobufjs from the schemas' descriptor sets.
  nlohmann::json mj;
  const std::string read_error =
      ::discern::testing::ReadMcapWithNode(node, results_mcap, &mj);
  ASSERT_TRUE(read_error.empty()) << read_error;
  EXPECT_EQ(mj["messageCount"], 10);
  std::map<std::string, nlohmann::json> by_topic;
  for (const nlohmann::json& c : mj["channels"]) {
    by_topic[c["topic"]] = c;
    EXPECT_EQ(c["messageEncoding"], "protobuf");
    EXPECT_EQ(c["count"], 2) << c["topic"];
    EXPECT_EQ(c["logTimesInOrder"], true) << c["topic"];
  }
  ASSERT_EQ(by_topic.size(), 5u);
  const nlohmann::json& image = by_topic["/discern/image"];
  EXPECT_EQ(image["schema"], "foxglove.RawImage");
  EXPECT_EQ(image["first"]["width"], 640);
  EXPECT_EQ(image["first"]["encoding"], "rgb8");
  EXPECT_EQ(image["first"]["step"], 1920);
  EXPECT_EQ(image["first"]["timestamp"]["seconds"],
            std::to_string(frames[0].timestamp_ns / 1000000000));
  const nlohmann::json& calibration = by_topic["/discern/camera_info"];
  EXPECT_EQ(calibration["schema"], "foxglove.CameraCalibration");
  EXPECT_EQ(calibration["first"]["K"][0], frames[0].color_intrinsics.fx);
  EXPECT_EQ(calibration["first"]["K"][2], frames[0].color_intrinsics.cx);
  const nlohmann::json& annotations = by_topic["/discern/annotations"];
  EXPECT_EQ(annotations["schema"], "foxglove.ImageAnnotations");
  // One text per structure, as many as the JSON results hold.
  EXPECT_EQ(annotations["first"]["texts"].size(),
            results[0][0]["structures"].size());
  EXPECT_THAT(annotations["first"]["texts"][0]["text"].get<std::string>(),
              HasSubstr("#0 "));
  EXPECT_GE(annotations["first"]["points"].size(),
            results[0][0]["structures"].size());
  const nlohmann::json& scene = by_topic["/discern/scene"];
  EXPECT_EQ(scene["schema"], "foxglove.SceneUpdate");
  EXPECT_EQ(scene["first"]["deletions"][0]["type"], "ALL");
  EXPECT_FALSE(scene["first"]["entities"].empty());
  const nlohmann::json& result = by_topic["/discern/result"];
  EXPECT_EQ(result["schema"], "discern.v1.AnalyzeResult");
  EXPECT_EQ(result["first"]["structures"].size(),
            results[0][0]["structures"].size());
  EXPECT_EQ(result["last"]["timestamp_ns"],
            std::to_string(frames[1].timestamp_ns));

  // --start-s / --duration-s pick frames by their recorded time (30 Hz).
  const RunResult window =
      Client({"--pipeline", "tabletop", "stream", (dir / "run.mcap").string(),
              "--rate", "max", "--start-s", "0.02", "--duration-s", "0.03"});
  ASSERT_EQ(window.exit_code, 0) << Describe(window);
  EXPECT_THAT(window.out, HasSubstr("1 frames sent, 1 results"));

  // A recording without a usable topic names what it has.
  const RunResult bad =
      Client({"stream", (dir / "run.mcap").string(), "--color-topic", "/nope"});
  EXPECT_EQ(bad.exit_code, 1) << Describe(bad);
  EXPECT_THAT(bad.err, HasSubstr("colour topic /nope is not in the recording"));
  EXPECT_THAT(bad.err, HasSubstr("/camera/color/camera_info "
                                 "(sensor_msgs/CameraInfo, cdr, 1 messages)"));
}

// analyze --mcap writes its one frame the same way, eval each scene; the
// subcommands that do not write MCAP refuse the flag rather than ignore it.
TEST_F(ClientE2E, AnalyzeWritesMcapAndOtherCommandsRefuseIt) {
  const std::string node = ::discern::testing::FindNode();
  if (node.empty())
    GTEST_SKIP() << "node not found (scripts/install_deps.sh installs it)";
  const fs::path dir = TempDir("analyze_mcap");
  ASSERT_EQ(
      Client({"synth", (dir / "tum").string(), "--frames", "1"}).exit_code, 0);
  const fs::path mcap = dir / "one.mcap";
  const RunResult r = Client(
      {"--pipeline", "tabletop", "--mcap", mcap.string(), "analyze", "--color",
       (dir / "tum" / "rgb" / "synth_000000.png").string(), "--depth",
       (dir / "tum" / "depth" / "synth_000000.png").string(), "--depth-scale",
       "5000", "--intrinsics", (dir / "tum" / "intrinsics.json").string()});
  ASSERT_EQ(r.exit_code, 0) << Describe(r);
  EXPECT_THAT(r.out, HasSubstr("mcap: " + mcap.string()));
  nlohmann::json j;
  const std::string error =
      ::discern::testing::ReadMcapWithNode(node, mcap, &j);
  ASSERT_TRUE(error.empty()) << error;
  EXPECT_EQ(j["messageCount"], 5);
  for (const nlohmann::json& c : j["channels"])
    EXPECT_EQ(c["count"], 1) << c["topic"];
  const RunResult bad = Client({"--mcap", (dir / "x.mcap").string(), "health"});
  EXPECT_EQ(bad.exit_code, 1);
  EXPECT_THAT(bad.err,
              HasSubstr("--mcap is written by stream, analyze and eval only"));
  // eval writes one message per channel and scene, a second apart.
  const fs::path scenes = dir / "eval.mcap";
  const RunResult ev = Client({"--pipeline", "tabletop", "--mcap",
                               scenes.string(), "eval", "synthetic:2"});
  ASSERT_EQ(ev.exit_code, 0) << Describe(ev);
  EXPECT_THAT(ev.out, HasSubstr("mcap: " + scenes.string()));
  const std::string eval_error =
      ::discern::testing::ReadMcapWithNode(node, scenes, &j);
  ASSERT_TRUE(eval_error.empty()) << eval_error;
  EXPECT_EQ(j["messageCount"], 10);
  for (const nlohmann::json& c : j["channels"])
    EXPECT_EQ(c["count"], 2) << c["topic"];
}

TEST_F(ClientE2E, StreamsAGlobOfPcdFiles) {
  DISCERN_REQUIRE_DATA(learn, "mosd/learn/learn0.pcd");
  const RunResult r = Client({"--pipeline", "tabletop", "stream",
                              (learn.parent_path() / "learn1*.pcd").string(),
                              "--rate", "max", "--max-frames", "2"});
  ASSERT_EQ(r.exit_code, 0) << Describe(r);
  EXPECT_THAT(r.out, HasSubstr("2 frames sent, 2 results"));
}

// A folder of PCDs mixing an unorganized cloud (learn0 without its grid and
// invalid points) and an organized one streams, and each frame's result is
// the one `analyze --pcd` gives for its file: without --intrinsics through the
// virtual camera, with them through that camera.
TEST_F(ClientE2E, StreamsAMixedPcdFolderAsItsFilesAnalyse) {
  DISCERN_REQUIRE_DATA(learn, "mosd/learn");
  const fs::path dir = TempDir("unorganized_folder");
  ASSERT_OK(
      ::discern::testing::WriteUnorganizedCopy(
          (learn / "learn0.pcd").string(), (dir / "learn0_flat.pcd").string())
          .status());
  fs::copy_file(learn / "learn1.pcd", dir / "learn1.pcd");
  const fs::path kinect = TempDir("unorganized_folder_k") / "kinect.json";
  ASSERT_OK(io::WriteIntrinsicsJson(kinect.string(), KinectIntrinsics()));
  for (const bool given : {false, true}) {
    SCOPED_TRACE(given ? "--intrinsics" : "virtual camera");
    const fs::path out =
        TempDir(given ? "unorganized_out_k" : "unorganized_out_v");
    const std::vector<std::string> camera =
        given ? std::vector<std::string>{"--intrinsics", kinect.string()}
              : std::vector<std::string>{};
    std::vector<std::string> stream = {"--pipeline", "tabletop", "--out",
                                       out.string(), "stream",   dir.string(),
                                       "--rate",     "max"};
    stream.insert(stream.end(), camera.begin(), camera.end());
    const RunResult s = Client(stream);
    ASSERT_EQ(s.exit_code, 0) << Describe(s);
    EXPECT_THAT(s.out, HasSubstr("2 frames sent, 2 results"));
    for (const std::string id : {"learn0_flat", "learn1"}) {
      SCOPED_TRACE(id);
      std::vector<std::string> analyze = {"--pipeline",
                                          "tabletop",
                                          "analyze",
                                          "--pcd",
                                          (dir / (id + ".pcd")).string(),
                                          "--json"};
      analyze.insert(analyze.end(), camera.begin(), camera.end());
      const RunResult a = Client(analyze);
      ASSERT_EQ(a.exit_code, 0) << Describe(a);
      const nlohmann::json single = nlohmann::json::parse(a.out);
      const nlohmann::json streamed = ReadJson(out / (id + ".json"));
      ASSERT_FALSE(single["structures"].empty());
      ASSERT_EQ(streamed["structures"].size(), single["structures"].size());
      for (size_t i = 0; i < single["structures"].size(); ++i) {
        EXPECT_EQ(streamed["structures"][i]["bbox"],
                  single["structures"][i]["bbox"]);
        EXPECT_EQ(streamed["structures"][i]["mask"],
                  single["structures"][i]["mask"]);
      }
      EXPECT_EQ(streamed["planes"].size(), single["planes"].size());
    }
  }
}

TEST_F(ClientE2E, AnalyzesAPcdFrameAsJson) {
  DISCERN_REQUIRE_DATA(learn0, "mosd/learn/learn0.pcd");
  const RunResult r = Client({"--pipeline", "tabletop", "analyze", "--pcd",
                              learn0.string(), "--json"});
  ASSERT_EQ(r.exit_code, 0) << Describe(r);
  const nlohmann::json j = nlohmann::json::parse(r.out);
  EXPECT_EQ(j["frame_id"], "learn0");
  EXPECT_FALSE(j["structures"].empty());
  EXPECT_FALSE(j["planes"].empty());  // the tabletop baseline finds the table
}

TEST_F(ClientE2E, AnalyzesColourDepthAndIntrinsicsFiles) {
  const fs::path tum = TempDir("analyze_files");
  ASSERT_EQ(Client({"synth", tum.string(), "--frames", "1"}).exit_code, 0);
  const fs::path out = TempDir("analyze_out");
  const RunResult r = Client(
      {"--pipeline", "tabletop", "--out", out.string(), "--labels", "analyze",
       "--color", (tum / "rgb" / "synth_000000.png").string(), "--depth",
       (tum / "depth" / "synth_000000.png").string(), "--depth-scale", "5000",
       "--intrinsics", (tum / "intrinsics.json").string()});
  ASSERT_EQ(r.exit_code, 0) << Describe(r);
  EXPECT_THAT(r.out, HasSubstr("frame synth_000000: "));
  EXPECT_THAT(r.out, HasSubstr("rank"));
  EXPECT_TRUE(fs::exists(out / "synth_000000.json"));
  EXPECT_TRUE(fs::exists(out / "synth_000000_labels.png"));
}

// An 800x600 camera without an intrinsics file: the client sends none (it
// never takes the Kinect's for another size) and the server derives them
// from the size, saying so.
TEST_F(ClientE2E, AnalyzesADepthImageAlone) {
  // A depth camera without a colour camera: --depth alone is a range-only
  // frame on the depth image's grid, which structure discovery and the plane
  // pipelines analyse, with the overlay drawn on the depth image.
  const fs::path tum = TempDir("analyze_depth_only");
  ASSERT_EQ(Client({"synth", tum.string(), "--frames", "1"}).exit_code, 0);
  for (const char* pipeline :
       {"structure_discovery", "tabletop", "hough_mean_shift"}) {
    const fs::path out = TempDir(std::string("depth_only_") + pipeline);
    const RunResult r =
        Client({"--pipeline", pipeline, "--out", out.string(), "--overlays",
                "analyze", "--depth",
                (tum / "depth" / "synth_000000.png").string(), "--depth-scale",
                "5000", "--intrinsics", (tum / "intrinsics.json").string()});
    ASSERT_EQ(r.exit_code, 0) << Describe(r);
    EXPECT_THAT(r.out, HasSubstr("analysed range-only")) << pipeline;
    const nlohmann::json j = ReadJson(out / "synth_000000.json");
    EXPECT_GT(j["object_count"].get<int>(), 0) << pipeline;
    const cv::Mat overlay = cv::imread(
        (out / "overlays" / "synth_000000.png").string(), cv::IMREAD_COLOR);
    ASSERT_FALSE(overlay.empty()) << pipeline;
    EXPECT_GT(cv::mean(overlay)[0], 20.0) << "the depth image, not black";
  }
}

TEST_F(ClientE2E, ImagesOfAnotherSizeWithoutIntrinsicsGetDerivedOnes) {
  const fs::path tum = TempDir("analyze_800");
  ASSERT_EQ(Client({"synth", tum.string(), "--frames", "1"}).exit_code, 0);
  for (const char* kind : {"rgb", "depth"}) {
    const fs::path path = tum / kind / "synth_000000.png";
    cv::Mat image = cv::imread(path.string(), cv::IMREAD_UNCHANGED);
    ASSERT_FALSE(image.empty());
    cv::resize(image, image, cv::Size(800, 600), 0, 0, cv::INTER_NEAREST);
    ASSERT_TRUE(cv::imwrite(path.string(), image));
  }
  const RunResult r = Client(
      {"--pipeline", "tabletop", "analyze", "--color",
       (tum / "rgb" / "synth_000000.png").string(), "--depth",
       (tum / "depth" / "synth_000000.png").string(), "--depth-scale", "5000"});
  ASSERT_EQ(r.exit_code, 0) << Describe(r);
  EXPECT_THAT(r.out, HasSubstr("warning: frame.color_intrinsics: missing; "
                               "derived from the 800x600 image with a "
                               "60-degree horizontal field of view"));
  EXPECT_THAT(r.out, HasSubstr("warning: frame.range_intrinsics: missing"));
}

// The find-object use: register a picture, then analyse a camera photo of
// another size given as a colour image alone (512x384, no --depth, no
// --intrinsics). The client sends no intrinsics, the server derives them and
// analyses the frame image-only, and the box is found where it was measured
// by hand (tests/core/recognition/recognizer_test.cc), without 3D.
TEST_F(ClientE2E, ColourOnlyPhotoFindsARegisteredPicture) {
  DISCERN_REQUIRE_DATA(box, "images/box.png");
  DISCERN_REQUIRE_DATA(scene, "images/box_in_scene.png");
  const RunResult reg =
      Client({"register", "--label", "box", "--image", box.string()});
  ASSERT_EQ(reg.exit_code, 0) << Describe(reg);
  const size_t at = reg.out.find("model_id=");
  ASSERT_NE(at, std::string::npos) << reg.out;
  const std::string id = std::to_string(std::atoll(reg.out.c_str() + at + 9));
  const fs::path out = TempDir("colour_only_out");
  const RunResult r = Client({"--recognition", "on", "--out", out.string(),
                              "analyze", "--color", scene.string()});
  // The model is not left for the other tests of the suite.
  const RunResult del = Client({"objects", "delete", id});
  EXPECT_EQ(del.exit_code, 0) << Describe(del);
  ASSERT_EQ(r.exit_code, 0) << Describe(r);
  EXPECT_THAT(r.out, HasSubstr("warning: frame.color_intrinsics: missing; "
                               "derived from the 512x384 image"));
  EXPECT_THAT(r.out, HasSubstr("warning: objects: the frame has no range "
                               "data"));
  const nlohmann::json j = ReadJson(out / "box_in_scene.json");
  EXPECT_FALSE(j["structures"].empty());
  EXPECT_EQ(j["object_count"], 0);
  ASSERT_FALSE(j["objects"].empty()) << r.out;
  const nlohmann::json& d = j["objects"][0];
  EXPECT_EQ(d["label"], "box");
  EXPECT_TRUE(d["centroid"].is_null());
  EXPECT_GE(d["inlier_count"].get<int>(), 30);
  ASSERT_EQ(d["quad"].size(), 4u);
  EXPECT_NEAR(d["quad"][0][0].get<double>(), 119.0, 6.0);
  EXPECT_NEAR(d["quad"][0][1].get<double>(), 162.0, 6.0);
}

TEST_F(ClientE2E, RegistersListsShowsAndDeletesAnObject) {
  const fs::path tum = TempDir("register");
  ASSERT_EQ(Client({"synth", tum.string(), "--frames", "1"}).exit_code, 0);
  const RunResult reg = Client({"register", "--label", "table_scene", "--image",
                                (tum / "rgb" / "synth_000000.png").string(),
                                "--box", "100,100,540,400"});
  ASSERT_EQ(reg.exit_code, 0) << Describe(reg);
  int64_t id = 0;
  const size_t at = reg.out.find("model_id=");
  ASSERT_NE(at, std::string::npos) << reg.out;
  id = std::atoll(reg.out.c_str() + at + 9);
  ASSERT_GT(id, 0);
  const RunResult list = Client({"objects", "list", "--json"});
  ASSERT_EQ(list.exit_code, 0) << Describe(list);
  std::set<int64_t> ids;
  const nlohmann::json models = nlohmann::json::parse(list.out);
  for (const nlohmann::json& m : models["models"]) {
    ids.insert(std::stoll(
        m["model_id"]
            .get<std::string>()));  // proto3 JSON writes int64 as a string
  }
  EXPECT_TRUE(ids.count(id)) << list.out;
  const RunResult show = Client({"objects", "show", std::to_string(id)});
  ASSERT_EQ(show.exit_code, 0) << Describe(show);
  EXPECT_THAT(show.out, HasSubstr("label=table_scene"));
  EXPECT_THAT(show.out, HasSubstr("view 0: 640x480"));
  const RunResult del = Client({"objects", "delete", std::to_string(id)});
  ASSERT_EQ(del.exit_code, 0) << Describe(del);
  const RunResult gone = Client({"objects", "show", std::to_string(id)});
  EXPECT_EQ(gone.exit_code, 1);
  EXPECT_THAT(gone.err, HasSubstr("NOT_FOUND"));
}

TEST_F(ClientE2E, EvaluatesScenesOfTheMosdLearnSet) {
  DISCERN_REQUIRE_DATA(learn, "mosd/learn");
  // Three scenes keep the test short; the whole-set figures are
  // docs/structure-discovery's.
  const RunResult r = Client({"--pipeline", "tabletop", "eval", learn.string(),
                              "--limit", "3", "--json"});
  ASSERT_EQ(r.exit_code, 0) << Describe(r);
  const nlohmann::json j = nlohmann::json::parse(r.out);
  EXPECT_EQ(j["overall"]["frames"], 3);
  EXPECT_GE(j["overall"]["objects"].get<int>(), 3);
  EXPECT_GT(j["overall"]["median_ms"].get<double>(), 0.0);
  EXPECT_THAT(r.err, HasSubstr("scene learn0 (boxes)"));
}

TEST_F(ClientE2E, EvalGoesOnPastFailingScenesAndExitsWithTheirCount) {
  DISCERN_REQUIRE_DATA(learn, "mosd/learn");
  const fs::path dir = TempDir("eval_failing");
  fs::copy_file(learn / "learn0.pcd", dir / "learn0.pcd",
                fs::copy_options::overwrite_existing);
  {
    std::ifstream in(learn / "learn1.pcd", std::ios::binary);
    std::string head(100000, '\0');
    in.read(head.data(), static_cast<std::streamsize>(head.size()));
    std::ofstream(dir / "learn1.pcd", std::ios::binary) << head;
  }
  std::ofstream(dir / "learn2.pcd") << "not a PCD\n";
  const RunResult r =
      Client({"--pipeline", "tabletop", "eval", dir.string(), "--json"});
  EXPECT_EQ(r.exit_code, 2) << Describe(r);
  EXPECT_THAT(r.err, HasSubstr("scene learn1 FAILED: INVALID_ARGUMENT"));
  EXPECT_THAT(r.err, HasSubstr("scene learn2 FAILED"));
  EXPECT_THAT(r.err, HasSubstr("2 of 3 scenes failed"));
  // The scene that could be read is scored all the same.
  const nlohmann::json j = nlohmann::json::parse(r.out);
  EXPECT_EQ(j["overall"]["frames"], 1);
  EXPECT_EQ(j["overall"]["objects"], 2);
}

TEST_F(ClientE2E, EvaluatesAnUnorganizedSceneAsItsOrganizedOne) {
  // learn0 without its grid and its invalid points (as three scenes of the
  // database are stored): eval reads it through the Kinect's camera and
  // scores it as the organized scene.
  DISCERN_REQUIRE_DATA(learn, "mosd/learn");
  const fs::path dir = TempDir("eval_unorganized");
  ASSERT_OK(::discern::testing::WriteUnorganizedCopy(
                (learn / "learn0.pcd").string(), (dir / "learn0.pcd").string())
                .status());
  const RunResult flat =
      Client({"--pipeline", "tabletop", "eval", dir.string(), "--json"});
  ASSERT_EQ(flat.exit_code, 0) << Describe(flat);
  const RunResult grid = Client({"--pipeline", "tabletop", "eval",
                                 learn.string(), "--limit", "1", "--json"});
  ASSERT_EQ(grid.exit_code, 0) << Describe(grid);
  const nlohmann::json a = nlohmann::json::parse(flat.out)["overall"];
  const nlohmann::json b = nlohmann::json::parse(grid.out)["overall"];
  EXPECT_EQ(a["frames"], 1);
  EXPECT_EQ(a["objects"], b["objects"]);
  for (const char* key : {"found_mask_rate", "mean_segmentation_mask_iou",
                          "uois_overlap_f", "uois_boundary_f"})
    EXPECT_NEAR(a[key].get<double>(), b[key].get<double>(), 1e-9) << key;
  EXPECT_GT(a["uois_overlap_f"].get<double>(), 0.9);
}

TEST_F(ClientE2E, EvaluatesSyntheticScenesIntoATable) {
  const fs::path out = TempDir("eval_report");
  const RunResult r = Client({"--pipeline", "tabletop", "--out", out.string(),
                              "--report", "eval", "synthetic:1"});
  ASSERT_EQ(r.exit_code, 0) << Describe(r);
  EXPECT_THAT(r.out, HasSubstr("synthetic"));
  EXPECT_THAT(r.out, HasSubstr("all"));
  EXPECT_TRUE(fs::exists(out / "index.html"));
  EXPECT_TRUE(fs::exists(out / "overlays" / "synthetic_1.png"));
}

TEST_F(ClientE2E, LoadReportsThroughputAndPercentiles) {
  const RunResult r = Client({"--pipeline", "tabletop", "load", "--streams",
                              "2", "--duration-s", "2", "--source",
                              "synthetic:1", "--mode", "realtime", "--json"});
  ASSERT_EQ(r.exit_code, 0) << Describe(r);
  const nlohmann::json j = nlohmann::json::parse(r.out);
  EXPECT_GT(j["results"].get<int>(), 0);
  EXPECT_EQ(j["results"].get<int>() + j["dropped"].get<int>(),
            j["frames_sent"].get<int>());
  EXPECT_EQ(j["errors"], 0);
  EXPECT_GT(j["throughput_fps"].get<double>(), 0.0);
  EXPECT_GE(j["latency_ms"]["p99"].get<double>(),
            j["latency_ms"]["p50"].get<double>());
  EXPECT_EQ(j["per_stream"].size(), 2u);
}

TEST_F(ClientE2E, BadFlagsGiveAClearError) {
  const RunResult rate = Client({"stream", "synthetic:1", "--rate", "fast"});
  EXPECT_EQ(rate.exit_code, 1);
  EXPECT_THAT(rate.err, HasSubstr("rate"));
  const RunResult pipeline =
      Client({"--pipeline", "magic", "stream", "synthetic:1"});
  EXPECT_EQ(pipeline.exit_code, 1);
  EXPECT_THAT(pipeline.err, HasSubstr("pipeline"));
  const RunResult missing = Client({"stream", "/nonexistent/folder"});
  EXPECT_EQ(missing.exit_code, 1);
  EXPECT_THAT(missing.err, HasSubstr("NOT_FOUND"));
  EXPECT_NE(Client({"frobnicate"}).exit_code, 0);
}

// Three replicas behind one comma list: the round_robin policy spreads the
// load's streams over all of them.
TEST(ClientRoundRobin, EveryReplicaReceivesStreams) {
  std::vector<std::unique_ptr<ServerProcess>> servers;
  std::string list;
  for (int i = 0; i < 3; ++i) {
    std::string error;
    servers.push_back(ServerProcess::Start(kServer, {}, &error));
    ASSERT_NE(servers.back(), nullptr) << error;
    list += (i > 0 ? "," : "") + servers.back()->address();
  }
  const RunResult r =
      RunProcess({kClient, "--server", list, "--pipeline", "tabletop", "load",
                  "--streams", "6", "--duration-s", "2", "--source",
                  "synthetic:1", "--mode", "realtime"});
  ASSERT_EQ(r.exit_code, 0) << Describe(r);
  EXPECT_THAT(r.out, HasSubstr("over 3 replica(s)"));
  for (const auto& server : servers) {
    const std::string metrics = server->Metrics();
    ASSERT_FALSE(metrics.empty());
    EXPECT_GT(testing::SumSamples(metrics, "discern_requests_total",
                                  "method=\"StreamAnalyze\""),
              0.0)
        << server->address() << "\n"
        << metrics.substr(0, 2000);
  }
}

TEST(ClientAuth, SendsTheBearerToken) {
  std::string error;
  auto server = ServerProcess::Start(kServer, {"--auth_tokens=s3cret"}, &error);
  ASSERT_NE(server, nullptr) << error;
  const RunResult none =
      RunProcess({kClient, "--server", server->address(), "info"});
  EXPECT_EQ(none.exit_code, 1);
  EXPECT_THAT(none.err, HasSubstr("UNAUTHENTICATED"));
  const RunResult wrong = RunProcess(
      {kClient, "--server", server->address(), "--token", "guess", "info"});
  EXPECT_EQ(wrong.exit_code, 1);
  EXPECT_THAT(wrong.err, HasSubstr("PERMISSION_DENIED"));
  const RunResult right = RunProcess(
      {kClient, "--server", server->address(), "--token", "s3cret", "info"});
  EXPECT_EQ(right.exit_code, 0) << Describe(right);
}

// A CA, a server certificate for 127.0.0.1 and a client certificate, made with
// the openssl tool.
bool MakeCertificates(const fs::path& dir, std::string* log) {
  const std::string d = dir.string();
  const std::vector<std::vector<std::string>> steps = {
      {"/usr/bin/openssl", "req", "-x509", "-newkey", "rsa:2048", "-nodes",
       "-days", "2", "-subj", "/CN=discern-test-ca", "-keyout", d + "/ca.key",
       "-out", d + "/ca.pem"},
      {"/usr/bin/openssl", "req", "-newkey", "rsa:2048", "-nodes", "-subj",
       "/CN=localhost", "-keyout", d + "/server.key", "-out",
       d + "/server.csr"},
      {"/usr/bin/openssl", "x509", "-req", "-in", d + "/server.csr", "-CA",
       d + "/ca.pem", "-CAkey", d + "/ca.key", "-CAcreateserial", "-days", "2",
       "-extfile", d + "/san.cnf", "-out", d + "/server.pem"},
      {"/usr/bin/openssl", "req", "-newkey", "rsa:2048", "-nodes", "-subj",
       "/CN=robot", "-keyout", d + "/client.key", "-out", d + "/client.csr"},
      {"/usr/bin/openssl", "x509", "-req", "-in", d + "/client.csr", "-CA",
       d + "/ca.pem", "-CAkey", d + "/ca.key", "-CAcreateserial", "-days", "2",
       "-out", d + "/client.pem"}};
  std::ofstream(dir / "san.cnf")
      << "subjectAltName=IP:127.0.0.1,DNS:localhost\n";
  for (const auto& step : steps) {
    const RunResult r = RunProcess(step, 60);
    if (r.exit_code != 0) {
      *log = Describe(r);
      return false;
    }
  }
  return true;
}

TEST(ClientTls, VerifiesTheServerAndPresentsAClientCertificate) {
  if (!fs::exists("/usr/bin/openssl"))
    GTEST_SKIP() << "openssl is not installed; cannot make test certificates";
  const fs::path dir = TempDir("tls");
  std::string log;
  ASSERT_TRUE(MakeCertificates(dir, &log)) << log;
  const std::string d = dir.string();
  std::string error;
  auto server = ServerProcess::Start(kServer,
                                     {"--tls_cert_file=" + d + "/server.pem",
                                      "--tls_key_file=" + d + "/server.key",
                                      "--tls_client_ca_file=" + d + "/ca.pem"},
                                     &error);
  ASSERT_NE(server, nullptr) << error;
  const RunResult plain =
      RunProcess({kClient, "--server", server->address(), "--attempts", "1",
                  "--deadline-ms", "3000", "info"});
  EXPECT_EQ(plain.exit_code, 1) << Describe(plain);
  const RunResult no_cert =
      RunProcess({kClient, "--server", server->address(), "--attempts", "1",
                  "--deadline-ms", "3000", "--tls-ca", d + "/ca.pem", "info"});
  EXPECT_EQ(no_cert.exit_code, 1) << Describe(no_cert);
  const RunResult mutual =
      RunProcess({kClient, "--server", server->address(), "--tls-ca",
                  d + "/ca.pem", "--tls-cert", d + "/client.pem", "--tls-key",
                  d + "/client.key", "info"});
  EXPECT_EQ(mutual.exit_code, 0) << Describe(mutual);
  EXPECT_THAT(mutual.out, HasSubstr("tls on"));
  const RunResult health =
      RunProcess({kClient, "--server", server->address(), "--tls-ca",
                  d + "/ca.pem", "--tls-cert", d + "/client.pem", "--tls-key",
                  d + "/client.key", "health"});
  EXPECT_EQ(health.exit_code, 0) << Describe(health);
}

}  // namespace
}  // namespace discern::client
