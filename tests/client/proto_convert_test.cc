// The client's conversions: frames to discern.v1 messages and results back, and
// the channel set-up.

#include "client/proto_convert.h"

#include <cstring>

#include "client/discern_client.h"
#include "client/result_json.h"
#include "client/rle.h"
#include "core/io/image_io.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "nlohmann/json.hpp"
#include "proto/wire_conversions.h"
#include "tests/testing/status_matchers.h"

namespace discern::client {
namespace {

using ::discern::testing::StatusIs;
using ::testing::HasSubstr;

RgbdFrame SmallFrame() {
  cv::Mat rgb(4, 6, CV_8UC3, cv::Scalar(10, 20, 30));
  rgb.at<cv::Vec3b>(1, 2) = cv::Vec3b(200, 100, 50);
  cv::Mat depth(4, 6, CV_32FC1, cv::Scalar(1.5f));
  CameraIntrinsics k{
      .width = 6, .height = 4, .fx = 5, .fy = 5, .cx = 2.5, .cy = 1.5};
  RgbdFrame f = MakeRegisteredFrame(rgb, depth, k);
  f.frame_id = "f1";
  f.timestamp_ns = 42;
  return f;
}

TEST(FrameToProto, SendsRawRgbAndFloatDepth) {
  ASSERT_OK_AND_ASSIGN(v1::Frame wire, FrameToProto(SmallFrame()));
  EXPECT_EQ(wire.frame_id(), "f1");
  EXPECT_EQ(wire.timestamp_ns(), 42);
  ASSERT_TRUE(wire.color().has_raw());
  EXPECT_EQ(wire.color().raw().format(), v1::PIXEL_FORMAT_RGB8);
  ASSERT_EQ(wire.color().raw().data().size(), 4u * 6 * 3);
  EXPECT_EQ(static_cast<uint8_t>(wire.color().raw().data()[(1 * 6 + 2) * 3]),
            200);
  ASSERT_TRUE(wire.range().has_raw_depth());
  EXPECT_EQ(wire.range().raw_depth().format(), v1::DEPTH_FORMAT_FLOAT32);
  float z = 0;
  std::memcpy(&z, wire.range().raw_depth().data().data() + 4 * 7, 4);
  EXPECT_EQ(z, 1.5f);
  EXPECT_EQ(wire.range_intrinsics().width(), 6u);
  EXPECT_FALSE(wire.has_range_to_color());  // identity is left unset
}

TEST(FrameToProto, EncodesPngsThatDecodeBack) {
  ASSERT_OK_AND_ASSIGN(v1::Frame wire,
                       FrameToProto(SmallFrame(), {.encode_png = true}));
  ASSERT_TRUE(wire.color().has_encoded());
  ASSERT_OK_AND_ASSIGN(cv::Mat rgb,
                       io::DecodeColorImage(wire.color().encoded().data()));
  EXPECT_EQ(rgb.at<cv::Vec3b>(1, 2), cv::Vec3b(200, 100, 50));
  ASSERT_TRUE(wire.range().has_depth_png());
  ASSERT_OK_AND_ASSIGN(
      cv::Mat depth,
      io::DecodeDepthImage(wire.range().depth_png().png(),
                           wire.range().depth_png().units_per_metre()));
  EXPECT_FLOAT_EQ(depth.at<float>(3, 5), 1.5f);
}

TEST(FrameToProto, RejectsAnInvalidFrame) {
  RgbdFrame f = SmallFrame();
  f.color_intrinsics.width = 7;
  EXPECT_THAT(FrameToProto(f).status(),
              StatusIs(absl::StatusCode::kInvalidArgument, ::testing::_));
}

v1::AnalyzeResult ResultWithMasks() {
  v1::AnalyzeResult r;
  r.set_frame_id("f1");
  r.set_image_width(3);
  r.set_image_height(2);
  // Structure discovery rank 0: mask 0 1 1 / 0 0 1 (counts 2 1 1 2); tabletop
  // rank 0: the whole image.
  v1::Structure* s = r.add_structures();
  s->set_pipeline(v1::PIPELINE_STRUCTURE_DISCOVERY);
  s->set_modality(v1::MODALITY_IMAGE);
  s->set_rank(0);
  s->set_score(-2.0);
  s->set_detection_index(0);
  s->mutable_mask()->set_height(2);
  s->mutable_mask()->set_width(3);
  for (uint32_t c : {2, 1, 1, 2}) s->mutable_mask()->add_counts(c);
  v1::Structure* t = r.add_structures();
  t->set_pipeline(v1::PIPELINE_TABLETOP);
  t->set_modality(v1::MODALITY_TABLETOP);
  t->set_detection_index(-1);
  t->mutable_mask()->set_height(2);
  t->mutable_mask()->set_width(3);
  for (uint32_t c : {0, 6}) t->mutable_mask()->add_counts(c);
  v1::Detection* d = r.add_detections();
  d->set_label("mug");
  d->set_structure_index(0);
  v1::StageTiming* timing = r.add_timings();
  timing->set_stage("total");
  timing->set_ms(3.0);
  return r;
}

TEST(FrameResultFromProto, KeepsTheFirstPipelineAndCutsMasksToTheirBoxes) {
  ASSERT_OK_AND_ASSIGN(FrameResult r, FrameResultFromProto(ResultWithMasks()));
  ASSERT_EQ(r.structures.size(), 1u);
  const Structure& s = r.structures[0];
  EXPECT_EQ(s.box.x_min, 1);
  EXPECT_EQ(s.box.y_min, 0);
  EXPECT_EQ(s.box.x_max, 2);
  EXPECT_EQ(s.box.y_max, 1);
  ASSERT_EQ(s.mask.size(), cv::Size(2, 2));
  EXPECT_EQ(s.mask.at<uint8_t>(0, 0), 255);
  EXPECT_EQ(s.mask.at<uint8_t>(1, 0), 0);
  EXPECT_EQ(StructureLabel(r, s), "mug");
  EXPECT_EQ(r.detections[0].structure, 0);
  ASSERT_OK_AND_ASSIGN(
      FrameResult tabletop,
      FrameResultFromProto(ResultWithMasks(),
                           {.pipeline = v1::PIPELINE_TABLETOP}));
  ASSERT_EQ(tabletop.structures.size(), 1u);
  EXPECT_EQ(tabletop.structures[0].box.width(), 3);
  EXPECT_EQ(tabletop.detections[0].structure,
            -1);  // its structure belongs to the other pipeline
}

TEST(FrameResultFromProto, DecodesTheLabelImage) {
  v1::AnalyzeResult in = ResultWithMasks();
  cv::Mat labels(2, 3, CV_16UC1, cv::Scalar(0));
  labels.at<uint16_t>(0, 1) = 1;
  ASSERT_OK_AND_ASSIGN(std::string png, io::EncodePng(labels));
  in.set_label_image_png(png);
  ASSERT_OK_AND_ASSIGN(FrameResult r, FrameResultFromProto(in));
  ASSERT_EQ(r.label_image.type(), CV_16UC1);
  EXPECT_EQ(r.label_image.at<uint16_t>(0, 1), 1);
  in.set_label_image_png("not a png");
  EXPECT_THAT(FrameResultFromProto(in).status(),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       HasSubstr("label_image_png")));
}

// A detection's pose goes onto the wire (DetectionToProto, what the server
// sends), back into the client's result and into the contract JSON; a
// detection without one has no pose message and "pose": null; a rotation that
// is not a unit quaternion is refused by field.
TEST(FrameResultFromProto, CarriesThePoseFromTheWireToTheJson) {
  Detection core;
  core.label = "mug";
  ObjectPose pose;
  pose.rotation = Eigen::Quaternionf(
      Eigen::AngleAxisf(0.5f, Eigen::Vector3f(1, 2, 3).normalized()));
  pose.translation_m = {0.1f, -0.05f, 0.9f};
  pose.reprojection_error_px = 0.7;
  pose.inlier_count = 42;
  pose.source = PoseSource::kFramePlane;
  pose.model_scale_m_per_px = 0.001;
  core.pose = pose;
  v1::AnalyzeResult in = ResultWithMasks();
  v1::Detection* d = in.mutable_detections(0);
  wire::DetectionToProto(core, d);
  d->set_structure_index(0);
  ASSERT_TRUE(d->has_pose());
  EXPECT_EQ(d->pose().source(), v1::POSE_SOURCE_FRAME_PLANE);
  EXPECT_EQ(d->pose().inliers(), 42u);
  EXPECT_FLOAT_EQ(d->pose().rotation().w(), pose.rotation.w());
  ASSERT_OK_AND_ASSIGN(FrameResult r, FrameResultFromProto(in));
  ASSERT_TRUE(r.detections[0].pose.has_value());
  EXPECT_TRUE(r.detections[0].pose->rotation.isApprox(pose.rotation, 1e-6f));
  ASSERT_OK_AND_ASSIGN(nlohmann::json j, FrameResultToJson(r));
  const nlohmann::json& p = j["objects"][0]["pose"];
  EXPECT_FLOAT_EQ(p["translation_m"][2].get<float>(), 0.9f);
  EXPECT_FLOAT_EQ(p["rotation_xyzw"][0].get<float>(), pose.rotation.x());
  EXPECT_FLOAT_EQ(p["rotation_xyzw"][3].get<float>(), pose.rotation.w());
  EXPECT_DOUBLE_EQ(p["reprojection_error_px"].get<double>(), 0.7);
  EXPECT_EQ(p["inliers"], 42);
  EXPECT_EQ(p["source"], "frame_plane");
  EXPECT_DOUBLE_EQ(p["model_scale_m_per_px"].get<double>(), 0.001);

  ASSERT_OK_AND_ASSIGN(FrameResult none,
                       FrameResultFromProto(ResultWithMasks()));
  EXPECT_FALSE(none.detections[0].pose.has_value());
  ASSERT_OK_AND_ASSIGN(j, FrameResultToJson(none));
  EXPECT_TRUE(j["objects"][0]["pose"].is_null());

  d->mutable_pose()->mutable_rotation()->set_w(0.0);
  d->mutable_pose()->mutable_rotation()->set_x(0.0);
  d->mutable_pose()->mutable_rotation()->set_y(0.0);
  d->mutable_pose()->mutable_rotation()->set_z(0.0);
  EXPECT_THAT(FrameResultFromProto(in).status(),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       HasSubstr("detections[0].pose.rotation")));
}

TEST(FrameResultFromProto, RejectsBadMasksAndIndices) {
  v1::AnalyzeResult in = ResultWithMasks();
  in.mutable_structures(0)->mutable_mask()->set_width(4);
  EXPECT_THAT(FrameResultFromProto(in).status(),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       HasSubstr("structures[0].mask")));
  in = ResultWithMasks();
  in.mutable_structures(0)->mutable_mask()->add_counts(1);
  EXPECT_THAT(
      FrameResultFromProto(in).status(),
      StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("sum to 7")));
  in = ResultWithMasks();
  in.mutable_structures(0)->set_detection_index(3);
  EXPECT_THAT(FrameResultFromProto(in).status(),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       HasSubstr("detection_index")));
  in = ResultWithMasks();
  in.set_image_width(0);
  EXPECT_THAT(
      FrameResultFromProto(in).status(),
      StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("image_width")));
}

TEST(ChannelTarget, ResolvesAListIntoOneRoundRobinTarget) {
  ASSERT_OK_AND_ASSIGN(std::string one, ChannelTarget("localhost:50051"));
  EXPECT_EQ(one, "localhost:50051");  // a single address is gRPC's to resolve
  ASSERT_OK_AND_ASSIGN(
      std::string list,
      ChannelTarget("127.0.0.1:1001, localhost:1002,127.0.0.1:1003"));
  EXPECT_EQ(list, "ipv4:127.0.0.1:1001,127.0.0.1:1002,127.0.0.1:1003");
  ASSERT_OK_AND_ASSIGN(std::string v6, ChannelTarget("[::1]:5,[::1]:6"));
  EXPECT_EQ(v6, "ipv6:[::1]:5,[::1]:6");
}

TEST(ChannelTarget, RejectsBadLists) {
  EXPECT_THAT(
      ChannelTarget("127.0.0.1,127.0.0.1:2").status(),
      StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("host:port")));
  EXPECT_THAT(
      ChannelTarget("127.0.0.1:0,127.0.0.1:2").status(),
      StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("1..65535")));
  EXPECT_THAT(ChannelTarget("127.0.0.1:1,[::1]:2").status(),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("mixed")));
  EXPECT_THAT(
      ChannelTarget("dns:///a:1,127.0.0.1:2").status(),
      StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("full target")));
  EXPECT_THAT(ChannelTarget(" , ").status(),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("empty")));
}

TEST(ServiceConfigJson, AsksForRoundRobinAndRetriesOnUnavailable) {
  const nlohmann::json config = nlohmann::json::parse(
      ServiceConfigJson({.max_attempts = 4, .initial_backoff_s = 0.5}));
  EXPECT_TRUE(config["loadBalancingConfig"][0].contains("round_robin"));
  const nlohmann::json& retry = config["methodConfig"][0]["retryPolicy"];
  EXPECT_EQ(retry["maxAttempts"], 4);
  EXPECT_EQ(retry["initialBackoff"], "0.500s");
  EXPECT_EQ(retry["retryableStatusCodes"][0], "UNAVAILABLE");
  EXPECT_EQ(config["methodConfig"][0]["name"][0]["service"],
            "discern.v1.Discern");
}

TEST(ConnectionOptions, ValidateNamesTheField) {
  EXPECT_THAT(
      Validate(ConnectionOptions{.servers = ""}),
      StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("servers")));
  EXPECT_THAT(
      Validate(ConnectionOptions{.max_attempts = 9}),
      StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("max_attempts")));
  EXPECT_THAT(
      Validate(ConnectionOptions{.tls_cert_file = "c.pem"}),
      StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("tls_cert_file")));
  EXPECT_THAT(
      DiscernClient::Create({.tls_ca_file = "/nonexistent/ca.pem"}).status(),
      StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("tls")));
}

}  // namespace
}  // namespace discern::client
