// The one-shot subcommands: analyze, register, objects, synth, health, info.

#include <filesystem>

#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "absl/strings/str_join.h"
#include "absl/strings/str_split.h"
#include "client/commands.h"
#include "client/foxglove_writer.h"
#include "client/internal/command_util.h"
#include "client/overlay.h"
#include "client/proto_convert.h"
#include "client/result_json.h"
#include "client/rle.h"
#include "core/common/default_intrinsics.h"
#include "core/common/status_macros.h"
#include "core/io/image_io.h"
#include "core/io/intrinsics_io.h"
#include "core/io/pcd_io.h"
#include "core/io/sequence.h"
#include "core/synth/sequence_generator.h"
#include "google/protobuf/util/json_util.h"

namespace discern::client {
namespace {

using Clock = std::chrono::steady_clock;

absl::StatusOr<RgbdFrame> ReadFrameFiles(const AnalyzeCommand& c) {
  if (!c.pcd.empty()) {
    if (!c.color.empty() || !c.depth.empty()) {
      return absl::InvalidArgumentError(
          "analyze: give either --pcd or --color/--depth, not both");
    }
    io::ReadPcdFrameOptions options;
    if (!c.intrinsics.empty()) {
      absl::StatusOr<CameraIntrinsics> k = io::ReadIntrinsics(c.intrinsics);
      if (!k.ok()) return k.status();
      options.intrinsics = *k;
      // An unorganized cloud is seen through the given camera; without one,
      // through a virtual camera that sees all of it.
      options.unorganized_in_intrinsics = true;
    }
    return io::ReadPcdFrame(c.pcd, options);
  }
  if (c.color.empty() && c.depth.empty())
    return absl::InvalidArgumentError(
        "analyze: --pcd FILE, --color FILE or --depth FILE is required");
  // Without --intrinsics: the Kinect's for a 640x480 image (the recorded data
  // discern ships with), otherwise none are sent and the server derives them
  // from the image size (IntrinsicsFromFieldOfView, the same values used
  // here) and says so in the result's warnings.
  auto intrinsics_for =
      [&](const cv::Mat& image) -> absl::StatusOr<CameraIntrinsics> {
    if (!c.intrinsics.empty()) {
      return io::ReadIntrinsics(c.intrinsics,
                                {.width = image.cols, .height = image.rows});
    }
    return image.cols == 640 && image.rows == 480
               ? KinectIntrinsics()
               : IntrinsicsFromFieldOfView(image.cols, image.rows);
  };
  auto read_depth = [&]() -> absl::StatusOr<cv::Mat> {
    if (!(c.depth_units_per_metre > 0.0))
      return absl::InvalidArgumentError("depth_units_per_metre: must be > 0");
    return io::ReadDepthImage(c.depth, c.depth_units_per_metre);
  };
  if (c.color.empty()) {
    // A depth camera alone: a range-only frame on the depth camera's grid.
    absl::StatusOr<cv::Mat> depth = read_depth();
    if (!depth.ok()) return depth.status();
    RgbdFrame frame;
    frame.range_kind = RangeKind::kDepthImage;
    frame.depth = *depth;
    absl::StatusOr<CameraIntrinsics> k = intrinsics_for(*depth);
    if (!k.ok()) return k.status();
    frame.range_intrinsics = *k;
    if (absl::Status s = SetRangeOnlyColorGrid(frame); !s.ok()) return s;
    frame.frame_id = std::filesystem::path(c.depth).stem().string();
    if (absl::Status s = Validate(frame); !s.ok()) return s;
    return frame;
  }
  absl::StatusOr<cv::Mat> rgb = io::ReadColorImage(c.color);
  if (!rgb.ok()) return rgb.status();
  absl::StatusOr<CameraIntrinsics> intrinsics = intrinsics_for(*rgb);
  if (!intrinsics.ok()) return intrinsics.status();
  const CameraIntrinsics k = *intrinsics;
  RgbdFrame frame;
  if (!c.depth.empty()) {
    absl::StatusOr<cv::Mat> depth = read_depth();
    if (!depth.ok()) return depth.status();
    frame = MakeRegisteredFrame(*rgb, *depth, k);
  } else {
    frame.color = *rgb;
    frame.color_format = ColorFormat::kRgb8;
    frame.color_intrinsics = k;
  }
  frame.frame_id = std::filesystem::path(c.color).stem().string();
  if (absl::Status s = Validate(frame); !s.ok()) return s;
  return frame;
}

std::string ModelLine(const v1::ObjectModel& m) {
  return absl::StrFormat("model_id=%d label=%s views=%d keypoints=%d 3d=%s",
                         m.model_id(), m.label(), m.view_count(),
                         m.keypoint_count(), m.has_3d() ? "yes" : "no");
}

std::string ToJson(const google::protobuf::Message& m) {
  std::string json;
  google::protobuf::util::JsonPrintOptions options;
  options.add_whitespace = true;
  options.preserve_proto_field_names = true;
  (void)google::protobuf::util::MessageToJsonString(m, &json, options);
  return json;
}

}  // namespace

absl::Status RunAnalyze(const CommandContext& context,
                        const AnalyzeCommand& command) {
  absl::StatusOr<RgbdFrame> frame = ReadFrameFiles(command);
  if (!frame.ok()) return frame.status();
  if (!command.frame_id.empty()) frame->frame_id = command.frame_id;
  absl::StatusOr<v1::AnalyzeOptions> options =
      ToAnalyzeOptions(context.analysis);
  if (!options.ok()) return options.status();
  absl::StatusOr<std::unique_ptr<OutputWriter>> writer =
      client_internal::MaybeWriter(context);
  if (!writer.ok()) return writer.status();
  absl::StatusOr<v1::Frame> wire =
      FrameToProto(*frame, {.encode_png = context.analysis.encode_png});
  if (!wire.ok()) return wire.status();
  if (command.pcd.empty() && command.intrinsics.empty() &&
      !(frame->color.cols == 640 && frame->color.rows == 480)) {
    // The server derives them (ReadFrameFiles).
    wire->clear_color_intrinsics();
    wire->clear_range_intrinsics();
  }
  absl::StatusOr<std::unique_ptr<DiscernClient>> client =
      client_internal::Connect(context);
  if (!client.ok()) return client.status();
  v1::AnalyzeRequest request;
  *request.mutable_frame() = *std::move(wire);
  *request.mutable_options() = *options;
  const Clock::time_point start = Clock::now();
  absl::StatusOr<v1::AnalyzeResponse> response = (*client)->Analyze(request);
  if (!response.ok())
    return absl::Status(response.status().code(),
                        absl::StrCat("Analyze: ", response.status().message()));
  absl::StatusOr<FrameResult> result = FrameResultFromProto(
      response->result(),
      {.pipeline = client_internal::FirstPipeline(*options)});
  if (!result.ok()) return result.status();
  result->latency_ms = client_internal::MsBetween(start, Clock::now());
  std::ostream& out = *context.out;
  if (command.json) {
    absl::StatusOr<nlohmann::json> json = FrameResultToJson(*result);
    if (!json.ok()) return json.status();
    out << json->dump(1) << "\n";
  } else {
    out << "frame " << result->frame_id << ": "
        << client_internal::ResultSummary(*result)
        << absl::StrFormat(" (round trip %.1f ms)\n", result->latency_ms);
    out << FormatTextTable(client_internal::StructureTable(*result, 20));
    if (!result->detections.empty())
      out << FormatTextTable(client_internal::DetectionTable(*result));
    for (const std::string& w : result->warnings)
      out << "warning: " << w << "\n";
  }
  if (!context.output.mcap.empty()) {
    absl::StatusOr<std::unique_ptr<FoxgloveWriter>> mcap =
        client_internal::MaybeMcap(context);
    if (!mcap.ok()) return mcap.status();
    DISCERN_RETURN_IF_ERROR(
        (*mcap)->Write(frame->timestamp_ns, *result, response->result(),
                       ColorAsRgb(*frame), frame->color_intrinsics));
    DISCERN_RETURN_IF_ERROR((*mcap)->Close());
    if (!command.json) out << "mcap: " << (*mcap)->path() << "\n";
  }
  if (*writer != nullptr) {
    result->color_intrinsics = frame->color_intrinsics;
    if (absl::Status s = (*writer)->Write(*result, OverlayBackground(*frame));
        !s.ok())
      return s;
    if (context.output.report) {
      Report report{
          .title = absl::StrCat("discern analyze: ", result->frame_id),
          .summary = {},
          .tables = {{"Structures",
                      client_internal::StructureTable(*result, 1000)},
                     {"Recognised objects",
                      client_internal::DetectionTable(*result)}},
          .frames = {}};
      for (const StageTiming& t : result->timings)
        report.summary.push_back({t.stage, absl::StrFormat("%.1f ms", t.ms)});
      if (absl::Status s = (*writer)->WriteReport(std::move(report)); !s.ok())
        return s;
    }
    if (!command.json) {
      out << "results: " << (*writer)->dir() << "\n";
      if (context.output.overlays || context.output.report)
        out << "overlays: " << (*writer)->overlay_dir() << "\n";
      if (context.output.report)
        out << "report: " << (*writer)->report_path() << "\n";
    }
  }
  return absl::OkStatus();
}

absl::Status RunRegister(const CommandContext& context,
                         const RegisterCommand& command) {
  if (command.label.empty())
    return absl::InvalidArgumentError("label: required");
  v1::RegisterObjectRequest request;
  request.set_label(command.label);
  if (!command.from_frame.empty()) {
    if (!command.images.empty())
      return absl::InvalidArgumentError(
          "register: give --image or --from-frame, not both");
    if (command.rank < 0)
      return absl::InvalidArgumentError("rank: must be >= 0");
    absl::StatusOr<RgbdFrame> frame = io::ReadPcdFrame(command.from_frame);
    if (!frame.ok()) return frame.status();
    absl::StatusOr<v1::Frame> wire = FrameToProto(*frame);
    if (!wire.ok()) return wire.status();
    absl::StatusOr<v1::AnalyzeOptions> options =
        ToAnalyzeOptions(context.analysis);
    if (!options.ok()) return options.status();
    *request.mutable_from_structure()->mutable_frame() = *std::move(wire);
    *request.mutable_from_structure()->mutable_options() = *options;
    request.mutable_from_structure()->set_structure_rank(
        static_cast<uint32_t>(command.rank));
  } else {
    if (command.images.empty())
      return absl::InvalidArgumentError(
          "register: --image FILE (one or more) or --from-frame PCD");
    if (!command.masks.empty() &&
        command.masks.size() != command.images.size()) {
      return absl::InvalidArgumentError(
          "mask: give one --mask per --image, or none");
    }
    if (!command.box.empty() && command.images.size() != 1) {
      return absl::InvalidArgumentError("box: applies to a single --image");
    }
    for (size_t i = 0; i < command.images.size(); ++i) {
      absl::StatusOr<std::string> bytes = io::ReadFileBytes(command.images[i]);
      if (!bytes.ok()) return bytes.status();
      v1::TrainingImage* view = request.add_images();
      view->mutable_image()->mutable_encoded()->set_data(*std::move(bytes));
      if (!command.masks.empty()) {
        absl::StatusOr<cv::Mat> mask =
            io::ReadColorImage(command.masks[i], {.keep_gray = true});
        if (!mask.ok()) return mask.status();
        if (mask->channels() != 1)
          return absl::InvalidArgumentError(
              absl::StrCat("mask: \"", command.masks[i], "\" must be grey"));
        absl::StatusOr<CocoRle> rle = EncodeRle(*mask);
        if (!rle.ok()) return rle.status();
        v1::RunLengthMask* m = view->mutable_region()->mutable_mask();
        m->set_height(rle->height);
        m->set_width(rle->width);
        for (uint32_t c : rle->counts) m->add_counts(c);
      } else if (!command.box.empty()) {
        std::vector<std::string> parts = absl::StrSplit(command.box, ',');
        int v[4];
        if (parts.size() != 4 || !absl::SimpleAtoi(parts[0], &v[0]) ||
            !absl::SimpleAtoi(parts[1], &v[1]) ||
            !absl::SimpleAtoi(parts[2], &v[2]) ||
            !absl::SimpleAtoi(parts[3], &v[3])) {
          return absl::InvalidArgumentError(absl::StrCat(
              "box: \"", command.box, "\" is not x_min,y_min,x_max,y_max"));
        }
        v1::BoundingBox* b = view->mutable_region()->mutable_box();
        b->set_x_min(v[0]);
        b->set_y_min(v[1]);
        b->set_x_max(v[2]);
        b->set_y_max(v[3]);
      }
    }
  }
  absl::StatusOr<std::unique_ptr<DiscernClient>> client =
      client_internal::Connect(context);
  if (!client.ok()) return client.status();
  absl::StatusOr<v1::RegisterObjectResponse> response =
      (*client)->RegisterObject(request);
  if (!response.ok()) {
    return absl::Status(
        response.status().code(),
        absl::StrCat("RegisterObject: ", response.status().message()));
  }
  *context.out << "registered " << ModelLine(response->model()) << "\n";
  return absl::OkStatus();
}

absl::Status RunObjects(const CommandContext& context,
                        const ObjectsCommand& command) {
  absl::StatusOr<std::unique_ptr<DiscernClient>> client =
      client_internal::Connect(context);
  if (!client.ok()) return client.status();
  std::ostream& out = *context.out;
  if (command.action == "list") {
    v1::ListObjectsRequest request;
    request.set_label(command.label);
    absl::StatusOr<v1::ListObjectsResponse> response =
        (*client)->ListObjects(request);
    if (!response.ok()) return response.status();
    if (command.json) {
      out << ToJson(*response) << "\n";
      return absl::OkStatus();
    }
    Table t{.header = {"model_id", "label", "views", "keypoints", "3d",
                       "created_unix_ms"},
            .rows = {}};
    for (const v1::ObjectModel& m : response->models()) {
      t.rows.push_back(
          {absl::StrCat(m.model_id()), m.label(), absl::StrCat(m.view_count()),
           absl::StrCat(m.keypoint_count()), m.has_3d() ? "yes" : "no",
           absl::StrCat(m.created_unix_ms())});
    }
    out << FormatTextTable(t) << response->models_size() << " models\n";
    return absl::OkStatus();
  }
  if (command.model_id <= 0)
    return absl::InvalidArgumentError("model_id: must be > 0");
  if (command.action == "show") {
    absl::StatusOr<v1::GetObjectResponse> response =
        (*client)->GetObject(command.model_id);
    if (!response.ok()) return response.status();
    if (command.json) {
      out << ToJson(response->model()) << "\n";
      return absl::OkStatus();
    }
    out << ModelLine(response->model()) << "\n";
    for (int i = 0; i < response->model().views_size(); ++i) {
      const v1::ModelView& v = response->model().views(i);
      out << absl::StrFormat(
          "  view %d: %dx%d, %d keypoints, outline of %d points\n", i,
          v.width(), v.height(), v.keypoint_count(), v.outline_size());
    }
    return absl::OkStatus();
  }
  if (command.action == "delete") {
    if (absl::Status s = (*client)->DeleteObject(command.model_id); !s.ok())
      return s;
    out << "deleted model_id=" << command.model_id << "\n";
    return absl::OkStatus();
  }
  return absl::InvalidArgumentError(
      absl::StrCat("objects: unknown action \"", command.action,
                   "\"; use list, show or delete"));
}

absl::Status RunSynth(const CommandContext& context,
                      const SynthCommand& command) {
  if (command.out_dir.empty())
    return absl::InvalidArgumentError("out: the folder to write is required");
  synth::SequenceOptions options;
  options.scene.seed = command.seed;
  options.frame_count = command.frames;
  absl::StatusOr<synth::SyntheticSequence> sequence =
      synth::GenerateSequence(options);
  if (!sequence.ok()) return sequence.status();
  std::vector<RgbdFrame> frames;
  frames.reserve(sequence->frames.size());
  for (synth::SyntheticScene& s : sequence->frames)
    frames.push_back(std::move(s.frame));
  std::error_code ec;
  std::filesystem::create_directories(command.out_dir, ec);
  if (ec)
    return absl::InternalError(absl::StrCat(
        "out: cannot create \"", command.out_dir, "\": ", ec.message()));
  if (absl::Status s = io::WriteTumSequence(command.out_dir, frames); !s.ok())
    return s;
  *context.out << "wrote " << frames.size() << " synthetic frames (seed "
               << command.seed << ") to " << command.out_dir
               << " in the TUM RGB-D layout\n";
  return absl::OkStatus();
}

absl::Status RunHealth(const CommandContext& context,
                       const std::string& service) {
  absl::StatusOr<std::unique_ptr<DiscernClient>> client =
      client_internal::Connect(context);
  if (!client.ok()) return client.status();
  absl::StatusOr<std::string> status = (*client)->HealthCheck(service);
  if (!status.ok())
    return absl::Status(status.status().code(),
                        absl::StrCat("health: ", status.status().message()));
  *context.out << (service.empty() ? "server" : service) << ": " << *status
               << "\n";
  if (*status != "SERVING")
    return absl::UnavailableError(absl::StrCat("health: ", *status));
  return absl::OkStatus();
}

absl::Status RunInfo(const CommandContext& context, bool json) {
  absl::StatusOr<std::unique_ptr<DiscernClient>> client =
      client_internal::Connect(context);
  if (!client.ok()) return client.status();
  absl::StatusOr<v1::GetServerInfoResponse> info = (*client)->GetServerInfo();
  if (!info.ok()) return info.status();
  std::ostream& out = *context.out;
  if (json) {
    out << ToJson(*info) << "\n";
    return absl::OkStatus();
  }
  std::vector<std::string> pipelines;
  for (int p : info->pipelines())
    pipelines.push_back(v1::Pipeline_Name(static_cast<v1::Pipeline>(p)));
  const v1::ServerLimits& l = info->limits();
  out << "version " << info->version() << ", pipelines "
      << absl::StrJoin(pipelines, ", ") << ", " << info->model_count()
      << " models, tls " << (info->tls() ? "on" : "off") << ", token auth "
      << (info->token_auth() ? "on" : "off") << "\n"
      << "model store: "
      << (info->model_store_backend().empty() ? "unknown"
                                              : info->model_store_backend())
      << " at revision " << info->model_store_revision() << "\n"
      << absl::StrFormat(
             "limits: receive %d bytes, send %d bytes, %d concurrent analyses, "
             "%d streams, queue %d (max %d), stream window %s, connection age "
             "%s\n",
             l.max_receive_message_bytes(), l.max_send_message_bytes(),
             l.max_concurrent_analyses(), l.max_streams(),
             l.default_queued_frames_per_stream(),
             l.max_queued_frames_per_stream(),
             l.stream_window_bytes() == 0
                 ? std::string("automatic")
                 : absl::StrFormat("%d bytes", l.stream_window_bytes()),
             l.max_connection_age_s() <= 0.0
                 ? std::string("unlimited")
                 : absl::StrFormat(
                       "%g s (grace %s)", l.max_connection_age_s(),
                       l.max_connection_age_grace_s() < 0.0
                           ? std::string("until calls end")
                           : absl::StrFormat("%g s",
                                             l.max_connection_age_grace_s())));
  Table t{.header = {"parameter", "default", "description"}, .rows = {}};
  for (const v1::ParameterInfo& p : info->parameters()) {
    t.rows.push_back(
        {p.name(), absl::StrFormat("%g", p.default_value()), p.description()});
  }
  out << FormatTextTable(t);
  return absl::OkStatus();
}

}  // namespace discern::client
