// Writes the fuzz seeds of tests/fuzz/corpus/<target>/ from the real data in
// DISCERN_DATA_DIR, each cut down to a few hundred bytes so that the fuzzer
// mutates real structure quickly, per target:
// - image: a 16x12 crop of a TUM colour frame as PNG, JPEG, TIFF, BMP and
//   PPM; its depth as 16-bit PNG and PGM.
// - pcd: an 8x6 crop of an mOSD cloud in ascii, binary and binary_compressed.
// - frame_proto: AnalyzeRequests of the TUM crop (raw, and PNG colour + depth
//   PNG).
// - analyze_request, stream_request: AnalyzeRequests / StreamAnalyzeRequests
//   (REAL_TIME) with every pipeline of the TUM crop (raw, PNG), of the mOSD
//   crop as an organized and as an unorganized point set, and of a colour-only
//   frame; a stream message without options.
// - rle: COCO RLE JSON and a discern.v1.RunLengthMask of a mask of the crop.
// - intrinsics: the PCL grabber XML, and the JSON and OpenCV YAML and XML
//   forms of TUM intrinsics.
// - config: a server YAML config.
// - mcap: recordings of two 16x12 TUM crops written by tests/node's
//   independent writer (zstd and lz4 chunks, big-endian CDR, unindexed with
//   CompressedImage and compressedDepth, PointCloud2, /tf_static, a file cut
//   short); needs node and tests/node's packages.
// - cdr: the first message of every topic of those recordings, behind the
//   cdr target's selector byte; ROS 1 messages of the ros1bag seeds with the
//   ROS 1 bit set.
// - ros1bag: ROS 1 bags of the same crops written by Debian's python3-rosbag
//   (bz2 and lz4 chunks, /tf_static, a bag cut short).
// Usage: make_seeds OUT_DIR (run by scripts/fuzz.sh --seeds; the output is
// committed).

#include <cstdio>
#include <filesystem>
#include <iostream>
#include <string>

#include "core/io/image_io.h"
#include "core/io/intrinsics_io.h"
#include "core/io/pcd_io.h"
#include "core/io/recording.h"
#include "discern/v1/discern_service.pb.h"
#include "opencv2/imgcodecs.hpp"
#include "opencv2/imgproc.hpp"
#include "server/proto_conversions.h"
#include "tests/testing/node_recordings.h"

namespace {

namespace fs = std::filesystem;

bool Write(const fs::path& path, const std::string& bytes) {
  fs::create_directories(path.parent_path());
  absl::Status s = discern::io::WriteFileBytes(path.string(), bytes);
  if (!s.ok()) std::cerr << path << ": " << s << "\n";
  return s.ok();
}

std::string Encode(const std::string& ext, const cv::Mat& bgr_or_depth) {
  std::vector<uchar> bytes;
  cv::imencode(ext, bgr_or_depth, bytes);
  return std::string(bytes.begin(), bytes.end());
}

int Run(const fs::path& data, const fs::path& out) {
  // Images: TUM freiburg2 frame 1, 16x12 crop of the centre.
  const cv::Rect crop(312, 234, 16, 12);
  absl::StatusOr<cv::Mat> rgb =
      discern::io::ReadColorImage((data / "tum/1.png").string());
  absl::StatusOr<cv::Mat> depth =
      discern::io::ReadDepthImage((data / "tum/1_depth.png").string(), 5000.0);
  if (!rgb.ok() || !depth.ok()) {
    std::cerr << "cannot read tum/1.png or tum/1_depth.png\n";
    return 1;
  }
  const cv::Mat small_rgb = (*rgb)(crop).clone();
  const cv::Mat small_depth_m = (*depth)(crop).clone();
  cv::Mat small_bgr;
  cv::cvtColor(small_rgb, small_bgr, cv::COLOR_RGB2BGR);
  cv::Mat small_depth_u16;
  small_depth_m.convertTo(small_depth_u16, CV_16UC1, 1000.0);
  bool ok = true;
  const fs::path img = out / "image";
  for (const char* ext : {".png", ".jpg", ".tiff", ".bmp", ".ppm"}) {
    ok &= Write(img / (std::string("color") + ext), Encode(ext, small_bgr));
  }
  ok &= Write(img / "depth16.png", Encode(".png", small_depth_u16));
  ok &= Write(img / "depth16.pgm", Encode(".pgm", small_depth_u16));

  // PCD: an 8x6 crop of mOSD learn scene 0 in the three encodings.
  absl::StatusOr<discern::PointCloud> cloud =
      discern::io::ReadPcd((data / "mosd/learn/learn0.pcd").string());
  if (!cloud.ok()) {
    std::cerr << "mosd/learn/learn0.pcd: " << cloud.status() << "\n";
    return 1;
  }
  discern::PointCloud part = discern::PointCloud::Organized(8, 6);
  for (int y = 0; y < 6; ++y) {
    for (int x = 0; x < 8; ++x) {
      part.at(x, y) = cloud->at(300 + x, 300 + y);
      if (cloud->HasColors())
        part.colors.push_back(
            cloud->colors[(300 + y) * cloud->width + 300 + x]);
    }
  }
  const std::pair<const char*, discern::io::PcdDataFormat> pcd_formats[] = {
      {"ascii.pcd", discern::io::PcdDataFormat::kAscii},
      {"binary.pcd", discern::io::PcdDataFormat::kBinary},
      {"binary_compressed.pcd", discern::io::PcdDataFormat::kBinaryCompressed}};
  for (const auto& [name, format] : pcd_formats) {
    const fs::path p = out / "pcd" / name;
    fs::create_directories(p.parent_path());
    absl::Status s =
        discern::io::WritePcd(p.string(), part, {.data_format = format});
    if (!s.ok()) {
      std::cerr << p << ": " << s << "\n";
      ok = false;
    }
  }

  // Frames on the wire.
  discern::RgbdFrame frame;
  frame.frame_id = "tum1";
  frame.color = small_rgb;
  frame.color_format = discern::ColorFormat::kRgb8;
  frame.depth = small_depth_m;
  frame.range_kind = discern::RangeKind::kDepthImage;
  discern::CameraIntrinsics k{.width = 16,
                              .height = 12,
                              .fx = 520.9,
                              .fy = 521.0,
                              .cx = 13.1,
                              .cy = 15.7};
  frame.color_intrinsics = k;
  frame.range_intrinsics = k;
  discern::v1::AnalyzeRequest request;
  absl::Status fs_status =
      discern::server::FrameToProto(frame, request.mutable_frame());
  if (!fs_status.ok()) {
    std::cerr << "FrameToProto: " << fs_status << "\n";
    return 1;
  }
  request.mutable_options()->add_pipelines(discern::v1::PIPELINE_TABLETOP);
  (*request.mutable_options()
        ->mutable_parameters())["tabletop.min_cluster_points"] = 5;
  ok &= Write(out / "frame_proto" / "raw.pb", request.SerializeAsString());
  request.mutable_frame()->mutable_color()->mutable_encoded()->set_data(
      Encode(".png", small_bgr));
  request.mutable_frame()->mutable_range()->mutable_depth_png()->set_png(
      Encode(".png", small_depth_u16));
  ok &= Write(out / "frame_proto" / "encoded.pb", request.SerializeAsString());

  // Requests through the server's request path (request_fuzz.cc): the TUM
  // crop as above, the mOSD crop as an organized and as an unorganized point
  // set with its colours as the image, and a colour-only frame (decoded for
  // structure discovery, refused by the range prerequisite of tabletop and
  // Hough + mean shift); as AnalyzeRequests and as StreamAnalyzeRequests.
  discern::v1::AnalyzeRequest tum_raw;
  if (!discern::server::FrameToProto(frame, tum_raw.mutable_frame()).ok())
    return 1;
  discern::v1::Frame cloud_frame;
  {
    cv::Mat colours(6, 8, CV_8UC3, cv::Scalar(0, 0, 0));
    for (int y = 0; y < 6; ++y) {
      for (int x = 0; x < 8; ++x) {
        if (!part.HasColors()) continue;
        const discern::Rgb8& c = part.colors[y * 8 + x];
        colours.at<cv::Vec3b>(y, x) = cv::Vec3b(c.r, c.g, c.b);
      }
    }
    discern::RgbdFrame f;
    f.frame_id = "learn0";
    f.color = colours;
    f.color_format = discern::ColorFormat::kRgb8;
    f.points = part;
    f.points.colors.clear();
    f.range_kind = discern::RangeKind::kPoints;
    // mOSD: fx = fy = 525, c = (319.5, 239.5); the crop starts at (300, 300).
    f.color_intrinsics = discern::CameraIntrinsics{
        .width = 8, .height = 6, .fx = 525, .fy = 525, .cx = 19.5, .cy = -60.5};
    f.range_intrinsics = f.color_intrinsics;
    absl::Status s = discern::server::FrameToProto(f, &cloud_frame);
    if (!s.ok()) {
      std::cerr << "FrameToProto (cloud): " << s << "\n";
      return 1;
    }
  }
  discern::v1::Frame unorganized = cloud_frame;
  unorganized.mutable_range()->mutable_points()->set_width(0);
  unorganized.mutable_range()->mutable_points()->set_height(0);
  unorganized.clear_range_intrinsics();
  discern::v1::Frame colour_only = *tum_raw.mutable_frame();
  colour_only.clear_range();
  colour_only.clear_range_intrinsics();
  colour_only.mutable_color()->mutable_encoded()->set_data(
      Encode(".png", small_bgr));

  discern::v1::AnalyzeOptions all_pipelines;
  all_pipelines.add_pipelines(discern::v1::PIPELINE_STRUCTURE_DISCOVERY);
  all_pipelines.add_pipelines(discern::v1::PIPELINE_TABLETOP);
  all_pipelines.add_pipelines(discern::v1::PIPELINE_HOUGH_MEAN_SHIFT);
  all_pipelines.set_top_n(5);
  all_pipelines.mutable_include_label_image()->set_value(true);
  all_pipelines.add_roles(discern::v1::STRUCTURE_ROLE_OBJECT);
  (*all_pipelines.mutable_parameters())["structure.image_k_min"] = 60;
  (*all_pipelines.mutable_parameters())["tabletop.min_cluster_points"] = 5;
  (*all_pipelines.mutable_parameters())["hough_mean_shift.hough.max_planes"] =
      2;
  const std::pair<const char*, const discern::v1::Frame*> request_frames[] = {
      {"tum_raw", &tum_raw.frame()},
      {"tum_png", &request.frame()},
      {"mosd_organized", &cloud_frame},
      {"mosd_unorganized", &unorganized},
      {"colour_only", &colour_only}};
  for (const auto& [name, f] : request_frames) {
    discern::v1::AnalyzeRequest analyze;
    *analyze.mutable_frame() = *f;
    *analyze.mutable_options() = all_pipelines;
    ok &= Write(out / "analyze_request" / (std::string(name) + ".pb"),
                analyze.SerializeAsString());
    discern::v1::StreamAnalyzeRequest stream;
    *stream.mutable_frame() = *f;
    *stream.mutable_options() = all_pipelines;
    stream.mutable_options()->set_stream_mode(
        discern::v1::STREAM_MODE_REAL_TIME);
    stream.mutable_options()->set_max_queued_frames(2);
    ok &= Write(out / "stream_request" / (std::string(name) + ".pb"),
                stream.SerializeAsString());
  }
  {
    // A later message of a stream: a frame without options.
    discern::v1::StreamAnalyzeRequest stream;
    *stream.mutable_frame() = cloud_frame;
    ok &= Write(out / "stream_request" / "no_options.pb",
                stream.SerializeAsString());
  }

  // RLE: the pixels nearer than the median depth of the crop.
  cv::Mat mask = small_depth_m < 1.5;
  mask.convertTo(mask, CV_8UC1);
  const discern::v1::RunLengthMask rle =
      discern::server::MaskToRle(mask, discern::PixelBox{0, 0, 15, 11}, 16, 12);
  std::string json = "{\"size\": [12, 16], \"counts\": [";
  for (int i = 0; i < rle.counts_size(); ++i)
    json += (i > 0 ? ", " : "") + std::to_string(rle.counts(i));
  json += "]}";
  ok &= Write(out / "rle" / "mask.json", json);
  ok &= Write(out / "rle" / "mask.pb", rle.SerializeAsString());

  // Intrinsics.
  const fs::path xml = data /
                       "pcl/grabber_sequences/"
                       "camera_intrinsics_frame_20121214T142255.814212.xml";
  absl::StatusOr<std::string> xml_bytes =
      discern::io::ReadFileBytes(xml.string());
  if (xml_bytes.ok())
    ok &= Write(out / "intrinsics" / "grabber.xml", *xml_bytes);
  absl::StatusOr<std::string> k_json = discern::io::IntrinsicsToJson(k);
  if (k_json.ok()) ok &= Write(out / "intrinsics" / "tum.json", *k_json);
  ok &= Write(out / "intrinsics" / "opencv.yaml",
              "%YAML:1.0\n---\nimage_width: 16\nimage_height: "
              "12\ncamera_matrix: !!opencv-matrix\n   rows: 3\n"
              "   cols: 3\n   dt: d\n   data: [ 520.9, 0., 13.1, 0., 521.0, "
              "15.7, 0., 0., 1. ]\n"
              "distortion_coefficients: !!opencv-matrix\n   rows: 1\n   cols: "
              "5\n   dt: d\n"
              "   data: [ 0.2, -0.8, 0., 0., 1.1 ]\n");
  ok &= Write(out / "intrinsics" / "opencv.xml",
              "<?xml version=\"1.0\"?>\n<opencv_storage>\n"
              "<image_width>16</image_width>\n<image_height>12</image_height>\n"
              "<camera_matrix type_id=\"opencv-matrix\">\n  <rows>3</rows>\n"
              "  <cols>3</cols>\n  <dt>d</dt>\n  <data>\n    520.9 0. 13.1 0. "
              "521.0 15.7 0. 0. 1.</data></camera_matrix>\n"
              "<distortion_coefficients>\n  <_>0.2</_><_>-0.8</_><_>0.</_><_>0."
              "</_><_>1.1</_></distortion_coefficients>\n</opencv_storage>\n");

  // Recordings by the independent writer, and their messages.
  {
    const std::string node = discern::testing::FindNode();
    if (node.empty()) {
      std::cerr << "node not found: the mcap and cdr seeds need it\n";
      return 1;
    }
    const fs::path work = fs::temp_directory_path() /
                          ("discern_seeds_" + std::to_string(getpid()));
    fs::remove_all(work);
    fs::create_directories(work);
    std::vector<discern::RgbdFrame> frames;
    for (int i = 0; i < 2; ++i) {
      discern::RgbdFrame f = frame;
      f.color = (*rgb)(crop + cv::Point(40 * i, 0)).clone();
      f.depth = (*depth)(crop + cv::Point(40 * i, 0)).clone();
      f.timestamp_ns = 1305031102175304000 + i * 33333333;
      frames.push_back(f);
    }
    const std::vector<std::pair<std::string, std::string>> variants = {
        {"zstd.mcap", "zstd_raw"},
        {"lz4_be.mcap", "lz4_bgr_mm_be"},
        {"plain.mcap", "plain_unindexed_compressed"},
        {"cloud.mcap", "cloud_fields"},
        {"tf.mcap", "tf_depth"},
        {"cut.mcap", "cut"}};
    const std::string error =
        discern::testing::WriteNodeRecordings(node, work, frames, variants);
    if (!error.empty()) {
      std::cerr << error << "\n";
      return 1;
    }
    // The first message of each topic, behind the cdr target's selector byte
    // (`ros1_bit` set for ROS 1 messages).
    static constexpr const char* kTypes[] = {
        "sensor_msgs/Image", "sensor_msgs/CompressedImage",
        "sensor_msgs/CameraInfo", "sensor_msgs/PointCloud2",
        "tf2_msgs/TFMessage"};
    auto write_cdr_seeds = [&](const discern::io::Recording& rec,
                               const std::string& variant, int ros1_bit) {
      std::vector<bool> seen(rec.topics().size());
      for (const discern::io::RecordingMessage& m : rec.messages()) {
        const discern::io::RecordingTopic& t = rec.topics()[m.topic];
        if (seen[m.topic] || t.encoding == discern::io::MessageEncoding::kOther)
          continue;
        seen[m.topic] = true;
        int selector = -1;
        for (int k = 0; k < 5; ++k) {
          if (t.type == kTypes[k]) selector = k;
        }
        absl::StatusOr<std::string> message = rec.Read(m);
        if (selector < 0 || !message.ok()) continue;
        std::string stem = variant + t.name;
        for (char& c : stem) {
          if (c == '/') c = '_';
        }
        ok &= Write(
            out / "cdr" / (stem + ".bin"),
            std::string(1, static_cast<char>(ros1_bit | selector)) + *message);
      }
    };
    for (const auto& [name, variant] : variants) {
      absl::StatusOr<std::string> bytes =
          discern::io::ReadFileBytes((work / name).string());
      if (!bytes.ok()) return 1;
      ok &= Write(out / "mcap" / name, *bytes);
      absl::StatusOr<std::unique_ptr<discern::io::Recording>> rec =
          discern::io::OpenMcapBytes(*bytes, name);
      if (!rec.ok()) {
        std::cerr << rec.status() << "\n";
        return 1;
      }
      write_cdr_seeds(**rec, variant, 0);
    }
    // ROS 1 bags by python3-rosbag.
    const std::string python = discern::testing::FindRosbagPython();
    if (python.empty()) {
      std::cerr << "python3-rosbag not found: the ros1bag seeds need it\n";
      return 1;
    }
    const std::vector<std::pair<std::string, std::string>> bags = {
        {"bz2.bag", "ros1_bz2"},
        {"lz4_tf.bag", "ros1_lz4"},
        {"cut.bag", "ros1_cut"}};
    if (std::string e =
            discern::testing::WriteRos1Bags(python, work, frames, bags);
        !e.empty()) {
      std::cerr << e << "\n";
      return 1;
    }
    for (const auto& [name, variant] : bags) {
      absl::StatusOr<std::string> bytes =
          discern::io::ReadFileBytes((work / name).string());
      if (!bytes.ok()) return 1;
      ok &= Write(out / "ros1bag" / name, *bytes);
      if (variant == "ros1_cut") continue;
      absl::StatusOr<std::unique_ptr<discern::io::Recording>> rec =
          discern::io::OpenRos1BagBytes(*bytes, name);
      if (!rec.ok()) {
        std::cerr << rec.status() << "\n";
        return 1;
      }
      write_cdr_seeds(**rec, variant, 0x80);
    }
    fs::remove_all(work);
  }

  // Server config.
  ok &= Write(
      out / "config" / "server.yaml",
      "host: 0.0.0.0\nport: 50051\nmetrics_port: 9090\nmodel_store: "
      "/var/lib/discern/models.db\n"
      "worker_threads: 2\nmax_streams: 16\nmax_receive_message_bytes: "
      "16777216\n"
      "auth_tokens: [abc, def]\nshutdown_grace_s: 5.5\nlog_level: warning\n");
  return ok ? 0 : 1;
}

}  // namespace

int main(int argc, char** argv) {
  const char* data = std::getenv("DISCERN_DATA_DIR");
  if (argc != 2 || data == nullptr) {
    std::cerr << "usage: DISCERN_DATA_DIR=... make_seeds OUT_DIR\n";
    return 2;
  }
  return Run(data, argv[1]);
}
