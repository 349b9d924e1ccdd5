// File: client/main.cc
//
// discern-client: flags (CLI11) -> client/commands.h. Exit status 0 on success,
// 1 when the command fails (the error is printed on stderr as "discern-client:
// CODE: message"), 2 for bad flags (CLI11's exit codes otherwise kept).
// docs/client.md has every subcommand with examples.

#include <cstdio>
#include <iostream>
#include <string>
#include <vector>

#include "CLI/CLI.hpp"
#include "absl/strings/cord.h"
#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "client/commands.h"
#include "client/progress.h"

namespace {

using discern::client::CommandContext;

absl::Status ParseParameters(const std::vector<std::string>& entries,
                             std::map<std::string, double>* out) {
  for (const std::string& e : entries) {
    const size_t eq = e.find('=');
    double value = 0.0;
    if (eq == std::string::npos || eq == 0 ||
        !absl::SimpleAtod(e.substr(eq + 1), &value)) {
      return absl::InvalidArgumentError(
          absl::StrCat("param: \"", e, "\" is not NAME=NUMBER"));
    }
    (*out)[e.substr(0, eq)] = value;
  }
  return absl::OkStatus();
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{
      "discern-client: stream RGB-D sequences to a discern server, analyse "
      "frames, manage object models, "
      "evaluate datasets, load-test and check health."};
  app.require_subcommand(1);
  app.fallthrough();  // common flags may come before or after the subcommand

  CommandContext context;
  discern::client::ConnectionOptions& connection = context.connection;
  discern::client::AnalysisSettings& analysis = context.analysis;
  std::vector<std::string> params;
  app.add_option("--server", connection.servers,
                 "server address host:port, or a comma list of replicas "
                 "balanced round-robin")
      ->capture_default_str();
  app.add_option("--deadline-ms", connection.deadline_ms,
                 "deadline per call (and per stream); 0 = none")
      ->capture_default_str();
  app.add_option("--attempts", connection.max_attempts,
                 "attempts on UNAVAILABLE (1..5), with exponential back-off")
      ->capture_default_str();
  app.add_option("--tls-ca", connection.tls_ca_file,
                 "PEM CA of the server certificate (turns TLS on)");
  app.add_option("--tls-cert", connection.tls_cert_file,
                 "PEM client certificate (mutual TLS)");
  app.add_option("--tls-key", connection.tls_key_file,
                 "PEM client private key (mutual TLS)");
  app.add_option("--tls-server-name", connection.tls_server_name,
                 "name to verify in the server certificate");
  app.add_option("--token", connection.token,
                 "bearer token sent as \"authorization: Bearer TOKEN\"");
  app.add_option("--pipeline", analysis.pipelines,
                 "pipelines: structure_discovery (default), tabletop, "
                 "hough_mean_shift; repeat for several")
      ->allow_extra_args(false);
  app.add_option("--top-n", analysis.top_n,
                 "at most this many structures per pipeline; 0 = all")
      ->capture_default_str();
  app.add_option("--recognition", analysis.recognition, "auto, on or off")
      ->capture_default_str();
  app.add_option("--param", params,
                 "parameter override NAME=VALUE (see `info`); repeatable")
      ->allow_extra_args(false);
  app.add_flag("--encode-png", analysis.encode_png,
               "send colour and depth as PNG rather than raw bytes");
  app.add_option("--out", context.output.dir,
                 "write <frame_id>.json per frame into this folder");
  app.add_option("--mcap", context.output.mcap,
                 "stream, analyze, eval: also write the results into this "
                 "MCAP file (Foxglove schemas: image, calibration, "
                 "annotations, 3D scene, the discern result), for Foxglove or "
                 "Lichtblick");
  app.add_flag("--labels", context.output.labels,
               "also write <frame_id>_labels.png (16-bit, 1 + rank, 0 none) "
               "and <frame_id>_objects.png (16-bit, 1 + object index among "
               "the OBJECT structures, 0 none)");
  app.add_option("--roles", analysis.roles,
                 "only structures of these roles: object, support, "
                 "background, unknown (objects lead the list); repeatable")
      ->allow_extra_args(false);
  app.add_flag("--overlays", context.output.overlays,
               "also write overlays/<frame_id>.png");
  app.add_flag("--report", context.output.report,
               "also write index.html with the overlays and the metrics");

  discern::client::StreamCommand stream;
  CLI::App* stream_cmd = app.add_subcommand(
      "stream", "send a recorded sequence over StreamAnalyze");
  stream_cmd
      ->add_option("source", stream.source,
                   "TUM folder, PCD folder or glob, PCL grabber folder, "
                   "color/depth/pose.txt folder, ROS 2 recording (.mcap, "
                   "rosbag2 folder, .db3), ROS 1 .bag, or synthetic[:N]")
      ->required();
  stream_cmd->footer(
      "Robot recordings (.mcap, rosbag2 folders with metadata.yaml, .db3, "
      "ROS 1 .bag):\n"
      "  colour  a sensor_msgs/Image or CompressedImage topic whose name "
      "holds none of depth, infra,\n"
      "          ir, disparity, confidence, mask: names with color, colour or "
      "rgb first, then Image\n"
      "          before CompressedImage, then by name\n"
      "  depth   a sensor_msgs/Image or CompressedImage .../compressedDepth "
      "topic whose name holds\n"
      "          depth: names with aligned or registered first, then Image "
      "before CompressedImage,\n"
      "          then by name (16UC1 in mm, 32FC1 in m)\n"
      "  cloud   the first sensor_msgs/PointCloud2 topic by name, when there "
      "is no depth topic\n"
      "  info    sensor_msgs/CameraInfo <image namespace>/camera_info, e.g. "
      "/camera/color/camera_info\n"
      "          for /camera/color/image_raw; else --intrinsics or the Kinect "
      "default\n"
      "  Colour and depth are paired one to one by header stamp, closest "
      "first, at most\n"
      "  --max-time-difference-s apart; depth-to-colour from /tf_static "
      "(identity when the frames\n"
      "  are the same). A recording cut short plays up to the cut, with a "
      "warning.");
  stream_cmd
      ->add_option("--rate", stream.rate, "recorded, max, or frames per second")
      ->capture_default_str();
  stream_cmd->add_flag("--loop", stream.loop, "start over at the end");
  stream_cmd
      ->add_option("--max-frames", stream.max_frames,
                   "stop after this many frames; 0 = one pass")
      ->capture_default_str();
  stream_cmd->add_option(
      "--start-s", stream.start_s,
      "start this many seconds into the source (its timestamps)");
  stream_cmd->add_option(
      "--duration-s", stream.duration_s,
      "play this many seconds of the source from --start-s (its timestamps; "
      "with --loop: seconds of sending); 0 = no limit");
  stream_cmd
      ->add_option("--max-time-difference-s",
                   stream.source_options.max_time_difference_s,
                   "pair colour and depth at most this far apart (TUM lists, "
                   "robot recordings)")
      ->capture_default_str();
  stream_cmd->add_option("--color-topic",
                         stream.source_options.topics.color_topic,
                         "robot recordings: the colour image topic");
  stream_cmd->add_option("--depth-topic",
                         stream.source_options.topics.depth_topic,
                         "robot recordings: the depth image topic");
  stream_cmd->add_option("--cloud-topic",
                         stream.source_options.topics.cloud_topic,
                         "robot recordings: a PointCloud2 topic to use "
                         "instead of depth");
  stream_cmd->add_option("--color-info-topic",
                         stream.source_options.topics.color_info_topic,
                         "robot recordings: the colour CameraInfo topic");
  stream_cmd->add_option("--depth-info-topic",
                         stream.source_options.topics.depth_info_topic,
                         "robot recordings: the depth CameraInfo topic");
  stream_cmd
      ->add_option("--mode", stream.mode,
                   "lossless (back-pressure) or realtime (newest frame wins)")
      ->capture_default_str();
  stream_cmd->add_option("--queue", stream.max_queued_frames,
                         "server-side queue of the stream; 0 = default");
  stream_cmd
      ->add_option("--seed", stream.source_options.synthetic_seed,
                   "seed of the synthetic sequence")
      ->capture_default_str();
  stream_cmd->add_option("--intrinsics", stream.source_options.intrinsics_path,
                         "intrinsics file for sequences that carry none");

  discern::client::AnalyzeCommand analyze;
  CLI::App* analyze_cmd = app.add_subcommand(
      "analyze", "analyse one frame from files through Analyze");
  analyze_cmd->add_option(
      "--pcd", analyze.pcd,
      "a coloured PCD file; an unorganized one is seen through --intrinsics, "
      "or without them through a 640x480 virtual camera at its origin that "
      "sees all its points");
  analyze_cmd->add_option("--color", analyze.color,
                          "colour image (PNG/JPEG/...)");
  analyze_cmd->add_option("--depth", analyze.depth,
                          "16-bit depth image registered to the colour image; "
                          "alone, a range-only frame on its own grid");
  analyze_cmd
      ->add_option("--depth-scale", analyze.depth_units_per_metre,
                   "depth units per metre (TUM: 5000)")
      ->capture_default_str();
  analyze_cmd->add_option(
      "--intrinsics", analyze.intrinsics,
      "intrinsics file (YAML/XML/JSON); default: Kinect 525 for 640x480 "
      "images, else derived by the server from the image size (60-degree "
      "horizontal field of view)");
  analyze_cmd->add_option("--frame-id", analyze.frame_id,
                          "frame id (default: the file stem)");
  analyze_cmd->add_flag(
      "--json", analyze.json,
      "print the result JSON (the --out contract) instead of a table");

  discern::client::RegisterCommand reg;
  CLI::App* register_cmd = app.add_subcommand(
      "register", "register an object model from images or a structure");
  register_cmd->add_option("--label", reg.label, "the object's label")
      ->required();
  register_cmd
      ->add_option("--image", reg.images,
                   "training image; repeat for several views")
      ->allow_extra_args(false);
  register_cmd
      ->add_option("--mask", reg.masks,
                   "mask per image (grey, non-zero = object)")
      ->allow_extra_args(false);
  register_cmd->add_option(
      "--box", reg.box,
      "x_min,y_min,x_max,y_max of the object in a single image");
  register_cmd->add_option("--from-frame", reg.from_frame,
                           "PCD frame whose structure --rank is the object");
  register_cmd->add_option("--rank", reg.rank, "rank of that structure")
      ->capture_default_str();

  discern::client::ObjectsCommand objects;
  CLI::App* objects_cmd =
      app.add_subcommand("objects", "list, show or delete object models");
  objects_cmd->require_subcommand(1);
  CLI::App* list_cmd = objects_cmd->add_subcommand("list", "list the models");
  list_cmd->add_option("--label", objects.label, "only this label");
  list_cmd->add_flag("--json", objects.json, "print JSON");
  CLI::App* show_cmd = objects_cmd->add_subcommand("show", "show one model");
  show_cmd->add_option("model_id", objects.model_id, "model id")->required();
  show_cmd->add_flag("--json", objects.json, "print JSON");
  CLI::App* delete_cmd =
      objects_cmd->add_subcommand("delete", "delete one model");
  delete_cmd->add_option("model_id", objects.model_id, "model id")->required();

  discern::client::EvalCommand eval;
  CLI::App* eval_cmd = app.add_subcommand(
      "eval", "evaluate a labelled dataset against its ground truth");
  eval_cmd
      ->add_option("dataset", eval.dataset,
                   "mOSD folder (learnN.pcd ...), synthetic[:N] (tabletop "
                   "scenes) or synthetic-clutter[-clean|-strong][:N] (8-20 "
                   "cluttered objects; Kinect, no or strong noise); N "
                   "scenes from seed --seed")
      ->required();
  eval_cmd
      ->add_option("--limit", eval.limit, "only the first N scenes; 0 = all")
      ->capture_default_str();
  eval_cmd
      ->add_option("--seed", eval.seed, "first seed of the synthetic scenes")
      ->capture_default_str();
  eval_cmd->add_flag("--json", eval.json, "print the summary as JSON");

  discern::client::LoadCommand load;
  CLI::App* load_cmd = app.add_subcommand(
      "load", "N concurrent streams for T seconds: throughput and latency");
  load_cmd->add_option("--streams", load.streams, "concurrent streams")
      ->capture_default_str();
  load_cmd->add_option("--duration-s", load.duration_s, "seconds of sending")
      ->capture_default_str();
  load_cmd
      ->add_option("--source", load.source,
                   "frames every stream cycles through")
      ->capture_default_str();
  load_cmd->add_option("--mode", load.mode, "lossless or realtime")
      ->capture_default_str();
  load_cmd->add_flag("--json", load.json, "print JSON");

  discern::client::SynthCommand synth;
  CLI::App* synth_cmd = app.add_subcommand(
      "synth", "write the synthetic sequence in the TUM RGB-D layout");
  synth_cmd->add_option("dir", synth.out_dir, "folder to write")->required();
  synth_cmd->add_option("--frames", synth.frames, "frames")
      ->capture_default_str();
  synth_cmd->add_option("--seed", synth.seed, "scene seed")
      ->capture_default_str();

  std::string health_service;
  CLI::App* health_cmd =
      app.add_subcommand("health", "exit 0 when the server reports SERVING");
  health_cmd->add_option("--service", health_service,
                         "service name; empty = the whole server");

  bool info_json = false;
  CLI::App* info_cmd = app.add_subcommand(
      "info", "print the server's version, pipelines, limits and parameters");
  info_cmd->add_flag("--json", info_json, "print JSON");

  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e);
  }
  context.tty = discern::client::IsTerminal(stdout);
  if (context.output.labels) analysis.object_image = true;
  absl::Status status = ParseParameters(params, &analysis.parameters);
  if (status.ok() && !context.output.mcap.empty() && !*stream_cmd &&
      !*analyze_cmd && !*eval_cmd) {
    status = absl::InvalidArgumentError(
        "mcap: --mcap is written by stream, analyze and eval only");
  }
  if (status.ok()) {
    if (*stream_cmd) {
      status = RunStream(context, stream);
    } else if (*analyze_cmd) {
      status = RunAnalyze(context, analyze);
    } else if (*register_cmd) {
      status = RunRegister(context, reg);
    } else if (*objects_cmd) {
      objects.action = *list_cmd ? "list" : *show_cmd ? "show" : "delete";
      status = RunObjects(context, objects);
    } else if (*eval_cmd) {
      status = RunEval(context, eval);
    } else if (*load_cmd) {
      status = RunLoad(context, load);
    } else if (*synth_cmd) {
      status = RunSynth(context, synth);
    } else if (*health_cmd) {
      status = RunHealth(context, health_service);
    } else if (*info_cmd) {
      status = RunInfo(context, info_json);
    }
  }
  std::cout << std::flush;
  if (!status.ok()) {
    std::cerr << "discern-client: " << absl::StatusCodeToString(status.code())
              << ": " << status.message() << "\n";
    int exit_status = 1;
    if (const auto payload =
            status.GetPayload(discern::client::kExitStatusPayload);
        payload.has_value() &&
        absl::SimpleAtoi(std::string(*payload), &exit_status) &&
        exit_status >= 1 && exit_status <= 125) {
      return exit_status;
    }
    return 1;
  }
  return 0;
}
