// File: client/commands.h
//
// The subcommands of discern-client as functions, so that main.cc only parses
// flags and tests can call them directly. Each returns OK or the first error
// (the executable prints it and exits 1) and writes its human-readable output
// to `context.out`. docs/client.md describes every subcommand with examples.
//
//   CommandContext context{.connection = {.servers = "127.0.0.1:50051"}};
//   absl::Status s = RunStream(context, {.source = "synthetic"});

#ifndef DISCERN_CLIENT_COMMANDS_H_
#define DISCERN_CLIENT_COMMANDS_H_

#include <cstdint>
#include <iostream>
#include <map>
#include <ostream>
#include <string>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "client/discern_client.h"
#include "client/frame_source.h"
#include "discern/v1/discern_service.pb.h"

namespace discern::client {

// A status payload holding the exit status (decimal) for the executable, for a
// command whose failure has a count: eval exits with the number of scenes
// that failed, at most kMaxFailureExitStatus.
inline constexpr char kExitStatusPayload[] = "discern.dev/exit_status";
inline constexpr size_t kMaxFailureExitStatus = 100;

// What to ask the server for (AnalyzeOptions).
struct AnalysisSettings {
  // "structure_discovery" (alias "structure"), "tabletop", "hough_mean_shift"
  // (alias "hough"); empty = the server's default (structure discovery). The
  // output files hold the first pipeline's structures.
  std::vector<std::string> pipelines;
  int top_n = 0;  // at most this many structures per pipeline; 0 = all. >= 0
  std::string recognition =
      "auto";  // "auto" (on when models exist), "on", "off"
  bool masks = true;
  bool features = true;
  bool label_image =
      false;  // ask for the server's scene label image (set by --labels)
  bool object_image =
      false;  // ask for the object segmentation image (set by --labels)
  // Only structures of these roles: "object", "support", "background",
  // "unknown"; empty = all.
  std::vector<std::string> roles;
  std::map<std::string, double>
      parameters;  // documented parameter overrides (GetServerInfo lists them)
  bool encode_png = false;  // send colour / depth as PNG rather than raw bytes
};

// The request options; kInvalidArgument naming the field for an unknown
// pipeline or recognition value, a repeated pipeline, a negative top_n.
absl::StatusOr<v1::AnalyzeOptions> ToAnalyzeOptions(
    const AnalysisSettings& settings);

struct OutputSettings {
  std::string dir;        // --out; empty = write no files
  bool labels = false;    // --labels
  bool overlays = false;  // --overlays
  bool report = false;    // --report
  std::string
      mcap;  // --mcap: the results as MCAP (foxglove_writer.h); empty = none
};

struct CommandContext {
  ConnectionOptions connection;
  AnalysisSettings analysis;
  OutputSettings output;
  std::ostream* out = &std::cout;
  bool tty = false;  // draw the progress bar in place (stdout is a terminal)
};

struct StreamCommand {
  std::string source;  // see frame_source.h
  FrameSourceOptions source_options;
  std::string rate = "recorded";  // "recorded" (the timestamps), "max" (as fast
                                  // as the server goes), or fps
  bool loop = false;   // start over at the end (frame ids get a "_passN" suffix
                       // after the first)
  int max_frames = 0;  // stop after this many frames; 0 = one pass (unbounded
                       // with loop). >= 0
  // The part of the source to play: from start_s seconds after its first
  // frame, for duration_s seconds of its timestamps (with loop: duration_s of
  // sending). >= 0; duration_s 0 = no limit.
  double start_s = 0.0;
  double duration_s = 0.0;
  std::string mode = "lossless";  // "lossless" (back-pressure) or "realtime"
                                  // (server keeps the newest frame)
  int max_queued_frames =
      0;  // the stream's server queue; 0 = the server's default. >= 0
};
absl::Status RunStream(const CommandContext& context,
                       const StreamCommand& command);

struct AnalyzeCommand {
  std::string pcd;  // an organized coloured PCD ...
  // ... or colour + depth (+ intrinsics file; default Kinect 525 when absent)
  std::string color;
  std::string depth;
  std::string intrinsics;
  double depth_units_per_metre =
      1000.0;            // > 0: 1000 for millimetres, 5000 for TUM
  std::string frame_id;  // default: the file's stem
  bool json = false;  // print the contract JSON on stdout rather than a table
};
absl::Status RunAnalyze(const CommandContext& context,
                        const AnalyzeCommand& command);

struct RegisterCommand {
  std::string label;
  std::vector<std::string> images;  // training views
  std::vector<std::string>
      masks;        // optional, one per image (non-zero = object)
  std::string box;  // optional "x_min,y_min,x_max,y_max" for a single image
  std::string from_frame;  // or: a PCD frame whose structure of rank `rank` is
                           // the object
  int rank = 0;
};
absl::Status RunRegister(const CommandContext& context,
                         const RegisterCommand& command);

struct ObjectsCommand {
  std::string action;    // "list", "show", "delete"
  std::string label;     // list: only this label
  int64_t model_id = 0;  // show / delete
  bool json = false;
};
absl::Status RunObjects(const CommandContext& context,
                        const ObjectsCommand& command);

// A scene that fails (unreadable, refused by the server, ...) is reported
// with its error and the run goes on; with its ground truth read it counts as
// found-nothing. The returned status is then kAborted naming every failed
// scene, with the count as kExitStatusPayload. A server that is unavailable
// ends the run.
struct EvalCommand {
  // A folder in the mOSD format (learnN.pcd / testN.pcd with labels), or
  // "synthetic[:N]" (N seeded scenes).
  std::string dataset;
  int limit = 0;      // use only the first this-many scenes; 0 = all. >= 0
  uint64_t seed = 1;  // synthetic scenes use seeds seed, seed + 1, ...
  int synthetic_scenes = 20;
  bool json = false;  // print the summary as JSON rather than the table
};
absl::Status RunEval(const CommandContext& context, const EvalCommand& command);

struct LoadCommand {
  int streams = 4;                     // concurrent StreamAnalyze calls, 1..256
  double duration_s = 10.0;            // > 0
  std::string source = "synthetic:4";  // frames cycled by every stream
  std::string mode = "lossless";
  bool json = false;
};
absl::Status RunLoad(const CommandContext& context, const LoadCommand& command);

struct SynthCommand {
  std::string out_dir;  // the TUM folder to write
  int frames = 30;      // 1..10000
  uint64_t seed = 1;
};
absl::Status RunSynth(const CommandContext& context,
                      const SynthCommand& command);

// OK when the server reports SERVING; kUnavailable with the reported status
// otherwise.
absl::Status RunHealth(const CommandContext& context,
                       const std::string& service);

// Prints GetServerInfo (version, pipelines, limits, parameters).
absl::Status RunInfo(const CommandContext& context, bool json);

}  // namespace discern::client

#endif  // DISCERN_CLIENT_COMMANDS_H_
